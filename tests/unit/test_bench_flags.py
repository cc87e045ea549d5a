"""`adavlg bench` flags that would point a benchmark at the wrong objects stop it first."""

from __future__ import annotations

from pathlib import Path

import pytest

from services.cli import main


@pytest.mark.parametrize("split", ["validation", "heldout"])
def test_type_priors_refuse_objects_outside_training(split: str, tmp_path: Path) -> None:
    # The priors rank served candidates: measured on evaluation objects they would leak them
    # into the product. Refused before any stack starts or file is written.
    out = tmp_path / "priors.json"
    with pytest.raises(SystemExit, match=f"--split {split}: .*training objects only"):
        main(["bench", "type-priors", "--split", split, "--out", str(out)])
    assert not out.exists()
