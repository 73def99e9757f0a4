"""A rank document records what fixes its samples; an analysis has its own document."""

from __future__ import annotations

import json

import numpy as np
import pytest

import fault_tolerance as ft


@pytest.mark.slow
def test_the_rank_document_records_its_sample_block() -> None:
    a = ft.rank("eq11-jacobian", orders=3, samples=64, sample_block=16, seed=1)
    b = ft.rank("eq11-jacobian", orders=3, samples=64, sample_block=64, seed=1)
    assert a.to_document()["sample_block"] == 16 and b.to_document()["sample_block"] == 64
    # the block is part of the sample stream: a rank is reproduced from its document
    again = ft.rank("eq11-jacobian", orders=3, samples=64, seed=1,
                    sample_block=a.to_document()["sample_block"])
    assert np.array_equal(again.measures, a.measures)


def test_an_analysis_has_the_analyze_document() -> None:
    J = np.random.default_rng(0).normal(size=(3, 5))
    doc = ft.analyze(J, 2).to_document()
    assert doc["schema"] == "fault-tolerance/analyze/1" and list(doc)[:2] == ["schema",
                                                                             "version"]
    assert doc["failures"][0]["worst"] == ft.analyze(J, 2).level(1).worst
    json.dumps(doc, allow_nan=False)
