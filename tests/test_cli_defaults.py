"""The command line takes its defaults and choices from the modules that apply them."""

import subprocess
import sys

import pytest

from archie_sim.cli import build_parser
from archie_sim.report import PLOT_MODES
from archie_sim.scenario import DEFAULT_HIP_LENGTH, DEFAULT_MARGIN
from archie_sim.scenario.generate import DEFAULT_RADIUS


def test_generate_defaults_are_the_generators():
    args = build_parser().parse_args(["generate", "--count", "1", "--obstacles", "3", "--out", "x"])
    assert tuple(args.radius) == DEFAULT_RADIUS
    assert (args.hip_length, args.margin) == (DEFAULT_HIP_LENGTH, DEFAULT_MARGIN)


@pytest.mark.parametrize("mode", PLOT_MODES)
def test_report_accepts_every_plot_mode_of_the_report(mode):
    assert build_parser().parse_args(["report", "DIR", "--plots", mode]).plots == mode


def test_report_rejects_other_plot_modes_and_leaves_the_default_to_the_report(capsys):
    assert build_parser().parse_args(["report", "DIR"]).plots is None  # write_report's default
    with pytest.raises(SystemExit) as exit_:
        build_parser().parse_args(["report", "DIR", "--plots", "some"])
    assert exit_.value.code == 2
    assert "invalid choice: 'some'" in capsys.readouterr().err


def test_building_the_parser_does_not_import_the_report():
    code = (
        "import sys; from archie_sim.cli import build_parser; build_parser(); print('archie_sim.report' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_a_sweep_without_plots_leaves_the_default_to_the_report(tmp_path):
    from archie_sim.sweep import SweepOptions, run_sweep

    seen = {}

    def report(sweep, **options):
        seen.update(options)

    scenario = tmp_path / "one.yaml"
    scenario.write_text("schema: 1\nname: one\nstart: [0, 0]\ngoal: [4, 0]\nobstacles: []\n")
    options = SweepOptions(paths=(str(scenario),), planners=("bintree",), out=str(tmp_path / "out"), simulate=False)
    assert options.plots is None
    run_sweep(options, report=report)
    assert "plots" not in seen  # so write_report's own default applies
    run_sweep(SweepOptions(**{**options.__dict__, "force": True, "plots": "none"}), report=report)
    assert seen["plots"] == "none"
