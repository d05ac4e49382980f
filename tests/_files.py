"""Helpers of tests that compare output folders byte for byte."""

from __future__ import annotations

import os


def folder_bytes(folder) -> dict:
    """``{relative path: file bytes}`` of every file below ``folder``."""
    out = {}
    for root, _, files in os.walk(folder):
        for f in files:
            p = os.path.join(root, f)
            with open(p, "rb") as fh:
                out[os.path.relpath(p, folder)] = fh.read()
    return out
