"""The wire contract: committed stubs are fresh, every bulk field is documented, compose valid."""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest

from services.runtime.protogen import PROTO_DIR, stale_stubs
from tests.helpers import ROOT


def test_committed_stubs_are_fresh() -> None:
    assert stale_stubs() == []


def test_every_ndarray_field_documents_dtype_and_shape() -> None:
    dtype_words = re.compile(r"float32|float64|uint8|uint16|int32|int64|bool")
    for proto in sorted((PROTO_DIR / "adavlg" / "v1").glob("*.proto")):
        lines = proto.read_text().splitlines()
        for i, line in enumerate(lines):
            if re.match(r"\s+NdArray \w+ = \d+;", line) and "message NdArray" not in line:
                comment = []
                j = i - 1
                while j >= 0 and lines[j].strip().startswith("//"):
                    comment.append(lines[j])
                    j -= 1
                text = " ".join(comment)
                assert dtype_words.search(text) and "[" in text, f"{proto.name}:{i + 1} {line}"


def test_compose_file_is_valid() -> None:
    exe = shutil.which("docker-compose")
    if exe is None:
        pytest.skip("docker-compose not installed (.ci/run installs it)")
    res = subprocess.run([exe, "-f", str(ROOT / "docker-compose.yml"), "config", "-q"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    services = subprocess.run([exe, "-f", str(ROOT / "docker-compose.yml"), "--profile", "sim",
                               "config", "--services"], capture_output=True, text=True).stdout
    assert set(services.split()) == {"perception", "reasoner", "mapper", "scorer", "tracker",
                                     "gateway", "harness"}
