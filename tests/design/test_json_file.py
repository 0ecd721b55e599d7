"""design/json_file.py: the one reading of the package's JSON files and its messages."""

import pytest

from design.json_file import check_format, known_version, read_json


def test_read_json_names_the_file(tmp_path):
    path = tmp_path / "x.json"
    path.write_text('{"a": [1, 2.5]}')
    assert read_json(path) == {"a": [1, 2.5]}
    path.write_text("{not json")
    with pytest.raises(ValueError, match=rf"^{path}: not valid JSON \(Expecting property name"):
        read_json(path)
    with pytest.raises(ValueError, match=r"^--config c.json: not valid JSON \("):
        read_json(path, where="--config c.json")
    with pytest.raises(ValueError, match=rf"^{path}: line 1: not valid JSON \(Expecting property name"
                                         r" enclosed in double quotes\)$"):
        read_json(path, invalid="{where}: line {err.lineno}: not valid JSON ({err.msg})")
    path.write_bytes(b'{"a": "\xe9"}')
    with pytest.raises(ValueError, match=rf"^{path}: not a text/JSON file \(not UTF-8\)$"):
        read_json(path)


def test_a_version_is_a_listed_number_never_a_bool():
    assert known_version(1, (1,)) and known_version(2, (1, 2))
    assert not known_version(True, (1,)) and not known_version(None, (1,)) and not known_version(3, (1, 2))
    assert check_format({"format": "f", "version": 1}, "x", "f", (1, 2)) == 1
    with pytest.raises(ValueError, match=r"^x: unknown format/version 'f'/True, expected 'f'/2$"):
        check_format({"format": "f", "version": True}, "x", "f", (1, 2))
    with pytest.raises(ValueError, match=r"^x: unknown format/version 'g'/1, expected 'f'/2 \(or 1\)$"):
        check_format({"format": "g", "version": 1}, "x", "f", (1, 2), expected="2 (or 1)")
