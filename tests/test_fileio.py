"""The shared readers and writers: the one JSON writer (never NaN) and the one CSV reader."""

import json
import math

import numpy as np
import pytest

from lgcf.errors import LgcfError
from lgcf.fileio import json_ready, json_text, read_csv_table


def test_json_text_writes_nan_and_inf_as_null_and_numpy_as_python():
    obj = {"nan": math.nan, "inf": np.float64(-np.inf), 3: (np.int64(2), np.array([1.5, np.nan])), "ok": 0.25}
    text = json_text(obj, indent=None)
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads(text) == {"nan": None, "inf": None, "3": [2, [1.5, None]], "ok": 0.25}
    assert json_ready(obj)["3"] == [2, [1.5, None]] and type(json_ready(obj)["3"][0]) is int


def test_csv_table_header_comments_blank_lines_and_line_numbers(tmp_path):
    f = tmp_path / "t.csv"
    f.write_text(" A , b \n# a comment\n1,2\n\n3,4e0\n")
    data, lines = read_csv_table(f, "table", ("a", "b"))
    assert data.tolist() == [[1.0, 2.0], [3.0, 4.0]] and lines.tolist() == [3, 5]
    f.write_text("1,2\n3,4\n")
    with pytest.raises(LgcfError, match=r"^table .*t.csv: line 1 must be the header 'a,b', got '1,2'$"):
        read_csv_table(f, "table", ("a", "b"))
    data, lines = read_csv_table(f, "table", ("a", "b"), header_required=False)
    assert data.tolist() == [[1.0, 2.0], [3.0, 4.0]] and lines.tolist() == [1, 2]
    f.write_text("x,y\n1,2\n")  # an unnamed header is skipped where the header is optional
    assert read_csv_table(f, "table", ("a", "b"), header_required=False)[1].tolist() == [2]
