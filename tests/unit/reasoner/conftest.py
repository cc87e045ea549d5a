"""The reasoner's tests share one MiniLM (about 8 s to load) and one in-memory store."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from services.embedding import default_embedder
from services.reasoner.core import HandTypes
from services.reasoner.store import KnowledgeStore


class HashingEmbedder:
    """Bag-of-words vectors from word hashes: deterministic and instant, for the tests of the
    store's bookkeeping (persistence, ids, validation) that do not depend on meaning."""

    name = "test-hashing-64"

    def __init__(self) -> None:
        self.calls = 0

    def encode(self, texts: list[str]) -> np.ndarray:
        self.calls += len(texts)
        out = np.zeros((len(texts), 64), np.float32)
        for i, text in enumerate(texts):
            for word in text.lower().split():
                out[i, int(hashlib.sha1(word.encode()).hexdigest(), 16) % 64] += 1.0
        out += 1e-6
        return out / np.linalg.norm(out, axis=1, keepdims=True)


@pytest.fixture
def hashing_embedder() -> HashingEmbedder:
    return HashingEmbedder()


@pytest.fixture(scope="session")
def minilm_store() -> KnowledgeStore:
    return KnowledgeStore(default_embedder(), None)


@pytest.fixture(scope="session")
def dh3_types() -> HandTypes:
    return HandTypes("dh3", ("pose1", "pose2", "pose3", "pose4"), (7, 14, 8, 27))


@pytest.fixture(scope="session")
def allegro_types() -> HandTypes:
    from services.reasoner.server import hand_types

    return hand_types("allegro")
