"""Shared fixtures: the repository root and the CLI binary the comparisons run."""

import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def root() -> pathlib.Path:
    return ROOT


@pytest.fixture(scope="session")
def cli(root):
    """A function running the `xrudder` binary (built by cargo in release, as CI's main job
    builds it; XRUDDER_CLI names another binary)."""
    exe = os.environ.get("XRUDDER_CLI")
    if not exe:
        subprocess.run(
            ["cargo", "build", "-q", "--release", "-p", "xrudder-cli"], cwd=root, check=True
        )
        exe = str(root / "target" / "release" / "xrudder")

    def run(*args: str) -> str:
        p = subprocess.run(
            [exe, "--quiet", *args], cwd=root, check=True, capture_output=True, text=True
        )
        return p.stdout

    return run
