"""Files only where they belong: every result path resolves inside output_dir."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import amb_analysis as aa
from amb_analysis.output_paths import OutputPathError, inside, safe_stem
from amb_analysis.outputs import write_result


@pytest.mark.parametrize("name", ["x/../../../name.csv", "../escape.json", "/etc/passwd",
                                  "a/../../b.png", "..", "."])
def test_traversal_is_refused(tmp_path, name):
    out = tmp_path / "out"
    out.mkdir()
    with pytest.raises(OutputPathError, match="resolves outside output_dir"):
        inside(out, name)


def test_a_symlink_inside_output_dir_cannot_lead_out(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "link").symlink_to(tmp_path)
    with pytest.raises(OutputPathError):
        inside(out, "link/stolen.csv")
    assert inside(out, "sub/ok.csv") == (out / "sub" / "ok.csv").resolve()


@pytest.mark.parametrize(("text", "stem"), [
    ("x/../../../name", "x_._._._name"), ("sensitivity_A", "sensitivity_A"),
    ("..hidden", "hidden"), ("a b\x00c", "a_b_c"), ("", "_"), ("-rf", "rf")])
def test_names_from_data_are_sanitised(text, stem):
    assert safe_stem(text) == stem
    assert "/" not in safe_stem(text) and not safe_stem(text).startswith(".")


def test_the_shared_writer_keeps_a_crafted_bearing_name_inside(tmp_path, flexible_amb_rotor):
    """The writer of the CLI, the analysis node and the library names files from the
    result (here a bearing name the schema would refuse, forced into the result)."""
    out = tmp_path / "analysis"
    r = aa.sensitivity(flexible_amb_rotor, "A", np.geomspace(1.0, 500.0, 20))
    r = dataclasses.replace(r, bearing="x/../../../name")
    files = write_result(r, out)
    assert len(files) == 4
    for f in files:
        assert out.resolve() in (tmp_path / f).resolve().parents, f
    assert sorted(p.name for p in out.iterdir()) == [
        f"sensitivity_x_._._._name_x.{e}" for e in ("csv", "json", "png", "rrd")]
    assert not any(p.name.startswith("name") for p in tmp_path.rglob("*") if p.parent != out)
