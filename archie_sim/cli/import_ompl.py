"""`archie-sim import FORMAT INPUT --out FOLDER`: turn external data into scenario files.

- ``ompl-circles DIR``: OMPL's circle benchmark (one scenario per query, point robot) plus an
  attribution README.
- ``ros-map MAP.yaml``: a ROS map_server map (`archie_sim.cli.import_ros_map`): its circle
  model and one schema-2 scenario per query.
"""

from __future__ import annotations

FORMATS = ("ompl-circles", "ros-map")


def register(subparsers) -> None:
    from archie_sim.cli import import_ros_map

    parser = subparsers.add_parser(
        "import",
        help="convert external benchmark data or a ROS map into scenario files",
        description=(
            "Convert external benchmark data into archie-sim scenario files. "
            "ompl-circles: INPUT is a folder holding OMPL's circle_obstacles.txt and circle_queries.txt "
            "(ompl/ompl, tests/resources); one scenario per query, for a point robot. "
            "ros-map: INPUT is a ROS map_server YAML file; writes its circle model and one schema-2 "
            "scenario per start/goal query (--queries drawn at random, --query given)."
        ),
    )
    parser.add_argument("format", choices=FORMATS, help="the input format")
    parser.add_argument("folder", metavar="INPUT", help="ompl-circles: the folder of input files; ros-map: MAP.yaml")
    parser.add_argument("--out", required=True, metavar="FOLDER", help="where to write the scenario files")
    import_ros_map.add_options(parser)
    parser.set_defaults(func=run)


def run(args) -> int:
    if args.format == "ros-map":
        from archie_sim.cli import import_ros_map

        return import_ros_map.run(args)
    from archie_sim.cli import import_ros_map as ros_options
    from archie_sim.scenario.ompl_circles import import_circles

    ros_options.refuse_options(args, "ompl-circles")
    written = import_circles(args.folder, args.out)
    scenarios = [p for p in written if p.suffix == ".yaml"]
    print(f"wrote {len(scenarios)} scenarios and {written[-1].name} to {args.out}")
    return 0
