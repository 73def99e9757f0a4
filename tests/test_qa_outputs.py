"""QA round 2, class 6: output files (issue 27).

The promise: every output written or none (nothing, not even a directory, when the command
fails), one file per output, the JSON ``written`` list complete, and names from files
escaped in every written header.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from fault_tolerance.errors import InputError
from fault_tolerance.io import files as outputs

RANK = ("rank", "eq11-jacobian", "--orders", "3", "--samples", "20", "--no-progress")


def test_out_inside_dh_out_dir_under_a_table_name_is_refused_before_work(run_cli, tmp_path):
    # Before: --out best/rank01-cand0000.csv and --dh-out-dir best/ wrote one file; the other
    # output was dropped without a word.
    d = tmp_path / "best"
    d.mkdir()
    code, out, err = run_cli(*RANK, "--dh-out-dir", str(d), "--out", str(d / "rank01-cand0000.csv"))
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "is in --dh-out-dir" in err and "give --out another name" in err
    assert list(d.iterdir()) == []
    code, out, err = run_cli(*RANK, "--dh-out-dir", str(d), "--out", str(d / "all.csv"), "--json")
    assert code == 0, err
    assert sorted(p.name for p in d.iterdir())[0] == "all.csv"


def test_two_names_of_one_file_are_refused_when_staged(tmp_path):
    target = tmp_path / "a.csv"
    link = tmp_path / "b.csv"
    link.symlink_to(target)
    with pytest.raises(InputError, match="are the same file"), outputs.deferred_outputs():
        outputs.write_text(target, "one")
        outputs.write_text(link, "two")
    assert not target.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["b.csv"]
    with outputs.deferred_outputs() as pending:  # the same name twice: the second wins
        outputs.write_text(target, "one")
        outputs.write_text(target, "two")
        pending.commit()
    assert target.read_text() == "two"


def test_a_failed_command_leaves_no_dh_out_dir(run_cli, tmp_path, monkeypatch):
    # Before: --dh-out-dir was created although stdout then failed.
    import sys

    class Full:
        encoding = "utf-8"

        def write(self, text):
            raise OSError(28, "No space left on device")

        def flush(self):
            raise OSError(28, "No space left on device")

    d = tmp_path / "best"
    monkeypatch.setattr(sys, "stdout", Full())
    code, _, err = run_cli(*RANK, "--dh-out-dir", str(d), "--json")
    assert code == 2 and "No space left on device" in err
    assert not d.exists()


def test_every_written_file_is_in_the_json(run_cli, tmp_path):
    # Before: the --html page was written but missing from 'written'.
    html, table = tmp_path / "c.html", tmp_path / "all.csv"
    code, out, err = run_cli(*RANK, "--view-index", "0", "--html", str(html), "--out",
                             str(table), "--json")
    assert code == 0, err
    written = json.loads(out)["written"]
    assert sorted(written) == sorted([str(html), str(table)])
    assert html.exists() and table.exists()


def test_a_newline_in_a_file_name_stays_in_one_header_line(run_cli, tmp_path):
    # Before: 'evil\n0,0,0,0\nx.csv' wrote three lines into the DH table's header, one of
    # them a forged data row.
    import fault_tolerance

    data = Path(fault_tolerance.__file__).parent / "robot" / "data" / "eq11-jacobian.csv"
    body = [line for line in data.read_text().splitlines() if not line.startswith("# name")]
    source = tmp_path / "evil\n0,0,0,0\nx.csv"
    source.write_text("\n".join(body) + "\n")
    d = tmp_path / "best"
    code, out, err = run_cli("rank", str(source), "--orders", "2", "--samples", "20", "--top",
                             "1", "--dh-out-dir", str(d), "--no-progress")
    assert code == 0, err
    (table,) = d.iterdir()
    header = [line for line in table.read_text().splitlines() if line.startswith("#")]
    assert "# name: evil\\n0,0,0,0\\nx-cand" in "\n".join(header)
    assert all(line.startswith(("#", "alpha,", "-", "0", "1", "2", "3"))
               for line in table.read_text().splitlines())
    rows = [line for line in table.read_text().splitlines() if not line.startswith("#")]
    assert len(rows) == 1 + 7  # the column names and the seven joints, no forged row
    from fault_tolerance.core.printable import comment_lines

    assert comment_lines(["a\nb"], name="x\r\ny", convention="standard") == [
        "# a\\nb", "# name: x\\r\\ny", "# convention: standard"]
