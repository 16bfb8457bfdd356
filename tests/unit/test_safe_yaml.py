"""The YAML reader for user input: duplicate keys, alias bombs, deep nesting, big files and
non-regular files are refused with MachineError naming only where the problem is."""

from __future__ import annotations

import os
import threading

import pytest
import yaml
from test_machine import base

from amb_model import safe_yaml
from amb_model.machine import Machine, MachineError


def write(tmp_path, text: str, name: str = "m.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_duplicate_keys_are_refused_with_their_path(tmp_path):
    text = yaml.safe_dump(base()).replace("gravity: false", "gravity: false\ngravity: true")
    with pytest.raises(MachineError, match=r": gravity: duplicate key \(at line \d+"):
        Machine.from_yaml(write(tmp_path, text))
    with pytest.raises(safe_yaml.YamlInputError, match=r"^a\[1\]\.x: duplicate key"):
        safe_yaml.load_text("a:\n  - {x: 1}\n  - {x: 1, y: 2, x: 3}\n")
    with pytest.raises(safe_yaml.YamlInputError, match=r"^rotor\.elements: duplicate key"):
        safe_yaml.load_text("rotor:\n  elements: []\n  elements: [1]\n")


def test_a_one_kilobyte_alias_bomb_is_refused_before_it_expands(tmp_path):
    lines = ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for i, name in enumerate("bcdefghi"):
        prev = "abcdefghi"[i]
        lines.append(f"{name}: &{name} [" + ",".join([f"*{prev}"] * 9) + "]")
    text = "\n".join(lines) + "\n"
    assert len(text) < 1024  # expands to 9^9 = 387 million strings
    with pytest.raises(MachineError) as info:
        Machine.from_yaml(write(tmp_path, text))
    message = str(info.value)
    assert "expands to more than" in message and "lol" not in message, message
    # many alias uses are refused on their count alone
    many = "x: &x 1\ny: [" + ",".join(["*x"] * (safe_yaml.MAX_ALIASES + 1)) + "]\n"
    with pytest.raises(safe_yaml.YamlInputError, match="more than 100 aliases"):
        safe_yaml.load_text(many)


def test_a_few_anchors_for_shared_sections_still_load(tmp_path):
    d = base()
    text = yaml.safe_dump(d)
    loaded = safe_yaml.load_text("s: &s {gain: 1.0e+4, tau: 3.0e-5}\nt: *s\nu: {<<: *s, tau: 0}\n")
    assert loaded == {"s": {"gain": 1e4, "tau": 3e-5}, "t": {"gain": 1e4, "tau": 3e-5},
                      "u": {"gain": 1e4, "tau": 0}}
    assert Machine.from_yaml(write(tmp_path, text)) == Machine.from_dict(d)


@pytest.mark.parametrize("opener,closer", [("[", "]"), ("{a: ", "}")])
def test_ten_thousand_deep_nesting_gives_machine_error_not_recursion_error(tmp_path, opener,
                                                                            closer):
    text = opener * 10_000 + "1" + closer * 10_000 + "\n"
    with pytest.raises(MachineError, match="nesting deeper than 32 levels at line 1"):
        Machine.from_yaml(write(tmp_path, text))


def test_block_style_deep_nesting_is_refused_too():
    text = "".join(f"{'  ' * i}k{i}:\n" for i in range(200)) + "  " * 200 + "v\n"
    with pytest.raises(safe_yaml.YamlInputError, match="nesting deeper than"):
        safe_yaml.load_text(text)


def test_a_file_larger_than_the_limit_is_refused_unread(tmp_path):
    path = tmp_path / "big.yaml"
    with path.open("w") as f:
        f.write("name: x\n# " + "p" * (safe_yaml.MAX_BYTES + 10) + "\n")
    with pytest.raises(MachineError, match=r"cannot read machine file \(larger than 1048576"):
        Machine.from_yaml(path)


def _load_in_thread(path):
    """Machine.from_yaml in a thread; the outcome, or 'blocked' if it never returns (the
    thread is a daemon: a regression hangs nothing but itself)."""
    out = []

    def target():
        try:
            Machine.from_yaml(path)
            out.append("loaded")
        except MachineError as exc:
            out.append(str(exc))

    t = threading.Thread(target=target, daemon=True)
    t.start()
    t.join(timeout=20.0)
    return out[0] if out else "blocked"


def test_a_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "machine.yaml"
    os.mkfifo(fifo)
    assert _load_in_thread(fifo) == f"{fifo}: cannot read machine file (not a regular file " \
                                    "(a FIFO))"


@pytest.mark.parametrize("path,kind", [("DIR", "a directory"), ("/dev/zero",
                                                                "a character device")])
def test_directories_and_devices_are_refused(tmp_path, path, kind):
    path = tmp_path if path == "DIR" else path
    assert _load_in_thread(path) == f"{path}: cannot read machine file (not a regular file " \
                                    f"({kind}))"


def test_errors_name_the_place_not_the_content(tmp_path):
    secret = "TOKEN_d41d8cd98f00b204"
    bad_syntax = f"name: fuzz\nrotor: [\n  {secret}: {{\n"
    with pytest.raises(MachineError) as info:
        Machine.from_yaml(write(tmp_path, bad_syntax))
    assert "not valid YAML at line" in str(info.value) and secret not in str(info.value)
    d = base()
    d["magnetic_bearings"][0]["sensor"]["gain"] = [secret] * 1000
    with pytest.raises(MachineError) as info:
        Machine.from_yaml(write(tmp_path, yaml.safe_dump(d), "b.yaml"))
    message = str(info.value)
    assert message.count("magnetic_bearings[0].sensor.gain") == 1 and secret not in message
    assert len(message) < 300, message


def test_non_utf8_and_empty_files(tmp_path):
    path = tmp_path / "latin.yaml"
    path.write_bytes(b"name: caf\xe9\n")
    with pytest.raises(MachineError, match=r"not UTF-8 text \(byte 9\)"):
        Machine.from_yaml(path)
    with pytest.raises(MachineError, match="machine: expected a mapping, got NoneType"):
        Machine.from_yaml(write(tmp_path, "", "empty.yaml"))
