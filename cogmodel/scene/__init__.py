"""Stage 1: metric scenes, their derived relations, and problem files."""

from cogmodel.scene.loading import DEFAULT_PROBLEMS, check_scene, load_problems, parse_problems
from cogmodel.scene.model import (
    DEFAULT_MASS,
    DEFAULT_SIZE,
    TABLE,
    Block,
    ConfigId,
    Pose,
    Problem,
    ProblemSet,
    Scene,
    Table,
    Tolerances,
)
from cogmodel.scene.relations import Orientation, Relations, orientation, relations

__all__ = [
    "DEFAULT_MASS",
    "DEFAULT_PROBLEMS",
    "DEFAULT_SIZE",
    "TABLE",
    "Block",
    "ConfigId",
    "Orientation",
    "Pose",
    "Problem",
    "ProblemSet",
    "Relations",
    "Scene",
    "Table",
    "Tolerances",
    "check_scene",
    "load_problems",
    "orientation",
    "parse_problems",
    "relations",
]
