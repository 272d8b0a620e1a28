"""Shared fixtures: where the data, the peers' reference files and the command line are.

The data folder is PRISM_DATA (CI sets it), else ../shared/data beside the workspace, as
prism_core::test_data has it; the peers' references sit beside it in ../shared/peers/refs.
Tests needing a file that is missing skip, saying which. The `prism` binary for the
command-line comparisons is PRISM_BIN, else target/release or target/debug of the workspace.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

import prism

WORKSPACE = Path(__file__).resolve().parents[2]


def data_dir() -> Path:
    return Path(os.environ.get("PRISM_DATA", WORKSPACE / ".." / "shared" / "data")).resolve()


def data_file(rel: str) -> Path:
    p = data_dir() / rel
    if not p.exists():
        pytest.skip(f"{p} is missing (set PRISM_DATA)")
    return p


def peer_ref(name: str) -> Path:
    p = data_dir().parent / "peers" / "refs" / name
    if not p.exists():
        pytest.skip(f"{p} is missing")
    return p


def prism_bin() -> str:
    env = os.environ.get("PRISM_BIN")
    if env:
        return env
    for p in (WORKSPACE / "target" / "release" / "prism", WORKSPACE / "target" / "debug" / "prism"):
        if p.exists():
            return str(p)
    found = shutil.which("prism")
    if found:
        return found
    pytest.skip("no prism binary (build it, or set PRISM_BIN)")


def marschner_lobb(n: int) -> np.ndarray:
    """The Marschner-Lobb signal as ``../shared/peers/marching_cubes.py --ml N`` and ``prism
    bench iso --ml N`` sample it: N points per axis on [-1, 1], float64 then float32,
    indexed [z, y, x]."""
    x = -1.0 + 2.0 * np.arange(n) / (n - 1)
    z, y, xx = np.meshgrid(x, x, x, indexing="ij")
    r = np.sqrt(xx * xx + y * y)
    alpha, fm = 0.25, 6.0
    v = (1.0 - np.sin(np.pi * z / 2.0) + alpha * (1.0 + np.cos(2.0 * np.pi * fm * np.cos(np.pi * r / 2.0)))) / (
        2.0 * (1.0 + alpha)
    )
    return np.ascontiguousarray(v.astype(np.float32))


def mesh_area(verts: np.ndarray, faces: np.ndarray) -> float:
    v = verts.astype(np.float64)
    a, b, c = v[faces[:, 0]], v[faces[:, 1]], v[faces[:, 2]]
    return float(0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1).sum())


@pytest.fixture(scope="session")
def bunny():
    """The Stanford bunny as loaded (triangles in file order)."""
    return prism.mesh.load(data_file("meshes/stanford_bunny/bun_zipper.ply"))
