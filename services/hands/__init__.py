"""Hand models as data: URDF + spec + grasp types + lookup tables."""

from services.hands.model import HandModel, LookupTables
from services.hands.registry import add_hand, list_hands, load_hand, user_hands_dir
from services.hands.spec import GraspTypeSpec, HandSpec, HandSpecError

__all__ = [
    "GraspTypeSpec",
    "HandModel",
    "HandSpec",
    "HandSpecError",
    "LookupTables",
    "add_hand",
    "list_hands",
    "load_hand",
    "user_hands_dir",
]
