"""`scorer gen-data --objects`: which objects a listing names, and which it refuses."""

from __future__ import annotations

from pathlib import Path

import pytest

from services.scorer.datagen import check_objects, parse_objects
from sim_harness.splits import SplitError


def test_entries_and_inclusive_ranges_keep_their_order() -> None:
    assert parse_objects("mug:7, random_urdf:3-5 box:0") == [
        ("mug", 7), ("random_urdf", 3), ("random_urdf", 4), ("random_urdf", 5), ("box", 0)]


def test_a_file_lists_objects_with_comments(tmp_path: Path) -> None:
    listing = tmp_path / "objects.txt"
    listing.write_text("# objects no root has\nrandom_urdf:10-11  # two\n\nbottle:42\n")
    assert parse_objects(f"@{listing}") == [
        ("random_urdf", 10), ("random_urdf", 11), ("bottle", 42)]


@pytest.mark.parametrize("text, names", [
    ("mug", "'mug'"), ("mug:x", "'mug:x'"), ("mug:9-3", "backwards"),
    ("teapot:1", "'teapot'"), ("mug:1,mug:0-2", "mug:1 is listed twice"), (" , ", "no object"),
    ("@/nonexistent/objects.txt", "no file"),
])
def test_bad_listings_are_refused_naming_the_entry(text: str, names: str) -> None:
    with pytest.raises(ValueError, match=names):
        parse_objects(text)


def test_objects_of_another_split_are_refused() -> None:
    check_objects([("random_urdf", 0), ("mug", 9_999)], "train")
    with pytest.raises(SplitError, match="850"):
        check_objects([("random_urdf", 3), ("random_urdf", 850)], "train")  # a validation one
    with pytest.raises(SplitError):
        check_objects([("mug", 25_000)], "train")  # held out
