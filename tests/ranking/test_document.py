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


def test_the_written_table_records_the_settings_behind_its_numbers(tmp_path):
    # stop 37's audit: only schema, source, samples, seed and score were written, so two
    # files of different settings (or a time-limited, partial one) could not be told apart
    import pyarrow.parquet as pq

    import fault_tolerance as ft

    res = ft.rank("eq11-jacobian", orders=3, samples=40, tip_length=0.5,
                  exclude_failures=["joint3"])
    path = res.write(tmp_path / "r.parquet")
    meta = {k.decode(): v.decode() for k, v in pq.read_schema(path).metadata.items()
            if not k.startswith(b"pandas")}
    assert meta["tip_length"] == "0.5" and meta["excluded_joints"] == "joint3"
    assert meta["max_failures"] == "1" and meta["timed_out"] == "false"
    assert meta["candidates"] == meta["requested"] == "3"
    assert meta["sample_block"] == str(res.sample_block) and meta["grouped"] in ("true", "false")
