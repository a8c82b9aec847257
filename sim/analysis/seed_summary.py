"""One table cell over training seeds, "mean +/- sd [worst]" (issue 24): every seed table of docs/nn.md."""

from __future__ import annotations

import math


def summary(values: list[float | None], digits: str, settling: bool, duration_s: float = 5.0) -> str:
    """"mean +/- sample sd [worst: the largest]"; a None (not settled in ``duration_s``) counts as ``duration_s``,
    which makes a settling mean a lower bound (">=")."""
    unsettled = any(v is None for v in values)
    if all(v is None for v in values):
        return f"> {duration_s:g}"
    numbers = [duration_s if v is None else v for v in values]
    mean = sum(numbers) / len(numbers)
    worst = f"> {duration_s:g}" if unsettled else f"{max(numbers):{digits}}"
    if len(numbers) == 1:
        return f"{'>= ' if unsettled else ''}{mean:{digits}}"
    sd = math.sqrt(sum((v - mean) ** 2 for v in numbers) / (len(numbers) - 1))
    return f"{'>= ' if unsettled and settling else ''}{mean:{digits}} +/- {sd:{digits}} [{worst}]"
