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


# Feix's 17 cells: types that share a hand configuration (reference/hands.md §2.1).
MERGED_CELLS: tuple[frozenset[int], ...] = tuple(frozenset(c) for c in (
    {1, 2, 3, 10, 11}, {4, 5, 15, 30}, {18, 19}, {16, 29, 32}, {6, 12, 13}, {7, 27}, {8, 14},
    {9, 24, 33}, {17}, {20}, {21}, {22}, {23}, {25}, {26}, {28}, {31},
))
_CELL_OF = {i: cell for cell in MERGED_CELLS for i in cell}
_WRAP_SIZE = {2: 0, 3: 1, 1: 2, 10: 2, 11: 2}


def _key(text: str) -> str:
    return "".join(ch for ch in text.lower() if ch.isalnum())


_BY_KEY = {_key(t.name): t.feix_id for t in FEIX.values()}


def feix_id_of(name: str) -> int | None:
    """Taxonomy number of a type written as "Medium Wrap", "medium_wrap", "3_Medium_Wrap"
    (Dexonomy) or "3"; None when it is none of the 33."""
    text = name.strip()
    head, _, rest = text.partition("_")
    if head.isdigit() and (not rest or _BY_KEY.get(_key(rest)) == int(head)):
        return int(head) if int(head) in FEIX else None
    return _BY_KEY.get(_key(text))


def type_affinity(a: int, b: int) -> float:
    """How well type b stands in for type a, in [0, 1]: 1 the same type, then the same Feix
    cell (hand configuration), the same class and opposition, the same class."""
    if a == b:
        return 1.0
    ta, tb = FEIX.get(a), FEIX.get(b)
    if ta is None or tb is None:
        return 0.0
    if _CELL_OF[a] is _CELL_OF[b]:
        # Within the wrap cell the nearer object size stands in better (small 1-3 cm, medium
        # 3-7 cm, large 6-12 cm; sphere and disk with the large).
        return 0.8 - 0.05 * abs(_WRAP_SIZE.get(a, 0) - _WRAP_SIZE.get(b, 0))
    if ta.grasp_class == tb.grasp_class and ta.opposition == tb.opposition:
        return 0.5
    if ta.grasp_class == tb.grasp_class:
        return 0.3
    return 0.1
