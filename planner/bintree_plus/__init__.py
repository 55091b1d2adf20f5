"""`bintree-plus`: the seed's tree planner, made safe, complete and near-optimal.

Metres and radians; angles counter-clockwise from +x. An orientation ``s`` is ``+1`` for
counter-clockwise travel around a disk's centre and ``-1`` for clockwise.

The seed's idea is kept: from a tree node X heading for the goal G, the obstacle in the way
is avoided on its left and on its right through waypoints built from tangents, and the
shortest branch to reach G wins. Each known flaw of the seed (the algorithm note,
`docs/algorithm.md`, flaws 1-6) has its fix, and each fix can be switched off to measure its gain:

1. `check_legs`: every new leg X -> waypoint is checked against all disks; a blocked leg
   avoids its blocker on the way to that waypoint (left and right again, up to
   `max_leg_depth` nested blockers) instead of being accepted.
2. `first_entered`: the obstacle chosen is the one segment X -> G enters first (smallest
   entry parameter), not the one whose centre is nearest to X.
3. `multi_waypoints`: instead of the single apex of two tangent lines, a disk is wrapped by
   as many circumscribed waypoints as the swept arc needs: the vertices of a fixed regular
   `polygon_sides`-gon circumscribed about each disk (so no Figure 93 overshoot and no
   parallel-tangent degeneracy at 180 degrees; fixed vertices also let branches merge).
   `tighten` then shortens the final path: shortcuts where a straight leg is free, and each
   run of waypoints around one disk is rebuilt from the exact tangent points of its
   neighbours with pieces of at most `tight_step` radians, around that disk or, where its
   wrap is blocked, around the first disk the straight leg between the neighbours enters
   (where the taut string rests). Every change is checked against all disks and kept only
   if collision-free and shorter.
4. `clusters`: a connected cluster of overlapping disks is one obstacle: its left and right
   extremes seen from X (the angular extent of the whole cluster) are the waypoints, taken
   among the cluster's polygon vertices that lie outside every disk. Where a cluster
   surrounds X (a pocket), the extreme *visible* vertices are used; where X lies between a
   disk and its polygon, the tangent from X enters that polygon at an extra point (`entry`).
   Walking around a cluster, a notch between two disks is crossed by a jump to the next
   hull vertex (`hull_steps`). Where the target lies in a pocket of the cluster (inside its
   convex hull, where the hull passes over it), the walk also follows the cluster's boundary
   from disk to disk, and the blocker alone is passed on both sides as well.
5. `bound`: best-first expansion by ``length so far + straight distance to G`` with
   branch-and-bound (a branch that cannot beat the best complete path is dropped; the first
   complete path taken off the queue is the best of the tree) and merging of branches that
   reach the same polygon vertex (only the shorter is kept). On maps of `weight_from` disks
   or more, the distance to G is weighted by `heuristic_weight` (weighted A*: the tree path
   found is at most that factor longer than the tree's shortest, with far fewer expansions).
   Off, the tree is expanded level by level like the seed's, every complete leaf is kept, and the shortest is chosen.
   (`skip_corners`: a child whose first leg turns back sharply is also tried straight from
   the waypoint before its parent, as Theta* does; the search's cost then follows the
   obstacles near the path, not the map's size, and a uniform grid (`planner.spatial`)
   culls the blocking tests on large maps.)
6. `fallback`: the search is capped at `max_nodes` expansions; when it hits the cap or runs
   out of branches (which proves nothing), the exact `planner.optimal` search answers
   instead, and ``stats["fallback"] = 1`` with ``stats["fallback_reason"]`` says so. A path
   that failed the final exact clearance check (which should never happen) also falls back.
   `no_path` is reported only when that exact search proves it.

Modules, one concept each:

- `parameters`: `BintreePlusPlanner`, the frozen dataclass of parameters and the entry point;
- `call`: one planning call (`PlanningCall`): builds the parts below, runs the search,
  tightens, does the final exact check, and falls back to `optimal` (fix 6);
- `disks`: the disks of a call and the segment-blocking tests (fixes 1 and 2);
- `polygons`: the circumscribed polygons (waypoints) and cluster vertex sets (fixes 3, 4);
- `avoidance`: the left/right avoidance waypoints and walks around an obstacle;
- `search`: the tree and its best-first / level-by-level expansion (fix 5);
- `tighten`: shortcuts and exact re-wrapping of the final path (fix 3);
- `circles`: small closed-form helpers (tangent angles, polyline lengths).
"""

from planner.bintree_plus.avoidance import LEFT, RIGHT
from planner.bintree_plus.parameters import BintreePlusPlanner

__all__ = ["BintreePlusPlanner", "LEFT", "RIGHT"]
