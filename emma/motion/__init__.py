"""Motion: paths through the workspace and the limits every command passes through.

- `limiter`: `Limiter`, joint position, velocity and acceleration limits and clearance,
  for both modes (SPEC section 7).
- `paths`: a TCP path round the contents, planned on the table's cells (`plan_path`), and
  its time scaling.
- `follower`: `PathFollower`, the path's next point, tick by tick.
- `preview`: what a target's path would be, before it is sent.
- `sweep`: a sweep over the waste surface, gripper down.
- `planning`: where a target or a sweep becomes a path the controller follows.

Start reading at `limiter.Limiter.apply`, then `paths.plan_path`.
"""

from emma.motion.follower import PathFollower
from emma.motion.limiter import Limiter, LimiterSettings
from emma.motion.paths import plan_path
from emma.motion.sweep import plan_sweep

__all__ = ["Limiter", "LimiterSettings", "PathFollower", "plan_path", "plan_sweep"]
