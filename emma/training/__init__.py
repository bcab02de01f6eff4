"""Training IK tables: the paper's method and what beats it.

- `profiles` and `evaluation`: what a node's configuration costs (error, clearance, shape).
- `es`: the (1+1) evolution strategy and the damped least-squares step per node.
- `coevolution`: neighbouring nodes pulled towards close configurations.
- `reachability`: which nodes are reachable, and a second opinion on those that are not.
- `trainer`: one run over a grid (`train`, `TrainerSettings`), and retraining for a world.
- `tile`, `tiles` and `backends`: a grid cut into tiles trained in parallel, inline, in a
  process pool or on a Ray cluster (`train_tiled`), the same table bit for bit.

Start reading at `trainer.train` and `TrainerSettings`, then `es`.
"""

from emma.training.backends import make_backend
from emma.training.tiles import train_tiled
from emma.training.trainer import TrainerSettings, TrainingProgress, train

__all__ = ["TrainerSettings", "TrainingProgress", "make_backend", "train", "train_tiled"]
