"""The Feix et al. 2016 grasp taxonomy (33 types), shared by the mapper, reasoner and docs.

Numbers, names and classes follow reference/hands.md §2.1.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class FeixType:
    feix_id: int
    name: str  # Feix name, e.g. "Large Diameter"
    grasp_class: str  # Power / Precision / Intermediate
    opposition: str  # Palm / Pad / Side
    example: str


FEIX: dict[int, FeixType] = {t.feix_id: t for t in (
    FeixType(1, "Large Diameter", "Power", "Palm", "2 L bottle"),
    FeixType(2, "Small Diameter", "Power", "Palm", "broom handle"),
    FeixType(3, "Medium Wrap", "Power", "Palm", "mug body"),
    FeixType(4, "Adducted Thumb", "Power", "Palm", "hammer handle"),
    FeixType(5, "Light Tool", "Power", "Palm", "spatula"),
    FeixType(6, "Prismatic 4 Finger", "Precision", "Pad", "bar or box from the top"),
    FeixType(7, "Prismatic 3 Finger", "Precision", "Pad", "marker"),
    FeixType(8, "Prismatic 2 Finger", "Precision", "Pad", "small block"),
    FeixType(9, "Palmar Pinch", "Precision", "Pad", "coin"),
    FeixType(10, "Power Disk", "Power", "Palm", "jar lid (twist)"),
    FeixType(11, "Power Sphere", "Power", "Palm", "apple"),
    FeixType(12, "Precision Disk", "Precision", "Pad", "CD"),
    FeixType(13, "Precision Sphere", "Precision", "Pad", "tennis ball by the tips"),
    FeixType(14, "Tripod", "Precision", "Pad", "golf ball"),
    FeixType(15, "Fixed Hook", "Power", "Palm", "bag or bucket handle"),
    FeixType(16, "Lateral", "Intermediate", "Side", "key"),
    FeixType(17, "Index Finger Extension", "Power", "Palm", "knife"),
    FeixType(18, "Extension Type", "Power", "Pad", "plate or tablet held flat"),
    FeixType(19, "Distal Type", "Power", "Pad", "scissors"),
    FeixType(20, "Writing Tripod", "Precision", "Side", "pen when writing"),
    FeixType(21, "Tripod Variation", "Intermediate", "Side", "chopstick"),
    FeixType(22, "Parallel Extension", "Precision", "Pad", "thin book"),
    FeixType(23, "Adduction Grip", "Intermediate", "Side", "card between fingers"),
    FeixType(24, "Tip Pinch", "Precision", "Pad", "needle"),
    FeixType(25, "Lateral Tripod", "Intermediate", "Side", "spoon"),
    FeixType(26, "Sphere 4 Finger", "Power", "Pad", "ball"),
    FeixType(27, "Quadpod", "Precision", "Pad", "egg"),
    FeixType(28, "Sphere 3 Finger", "Power", "Pad", "tennis ball"),
    FeixType(29, "Stick", "Intermediate", "Side", "thin stick"),
    FeixType(30, "Palmar", "Power", "Palm", "plate or book against the palm"),
    FeixType(31, "Ring", "Power", "Pad", "cup handle"),
    FeixType(32, "Ventral", "Intermediate", "Side", "pen along the fingers"),
    FeixType(33, "Inferior Pincer", "Precision", "Pad", "marble"),
)}


def feix_name(feix_id: int) -> str:
    """Feix name of a taxonomy number; '' for 0 (a hand-specific type outside the taxonomy)."""
    entry = FEIX.get(feix_id)
    return entry.name if entry else ""
