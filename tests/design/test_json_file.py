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


def test_depth_counts_arrays_and_objects_but_not_brackets_in_strings():
    from design.json_file import json_depth

    assert json_depth("1") == 0 and json_depth("[]") == 1
    assert json_depth('{"a": "[[[[{{", "b": [1, {"c": "\\"[["}]}') == 3
    assert json_depth("[" * 65 + "]" * 65) == 65


def test_a_document_deeper_or_larger_than_the_limits_is_refused_before_parsing(tmp_path, monkeypatch):
    import design.json_file as json_file
    from systems.arm_parameters import ArmParameters

    path = tmp_path / "x.json"
    path.write_text("[" * 65 + "]" * 65)
    with pytest.raises(ValueError, match=rf"^{path}: arrays/objects nested 65 deep, more than the 64 a JSON "
                                         r"file of this package may have$"):
        read_json(path)
    with pytest.raises(ValueError, match=rf"^{path}: arrays/objects nested 65 deep, more than the 64"):
        ArmParameters.load(path)  # systems/' own reader: the same limit and message
    path.write_text("[" * 64 + "]" * 64)
    assert isinstance(read_json(path), list)  # 64 deep is read
    path.write_text("[" * 100000 + "]" * 100000)
    with pytest.raises(ValueError, match="nested 100000 deep"):  # not RecursionError
        read_json(path)
    monkeypatch.setattr(json_file, "MAX_JSON_BYTES", 10)
    path.write_text('{"a": [1, 2, 3]}')
    with pytest.raises(ValueError, match=rf"^{path}: larger than 0 MiB; not a JSON file of this package$"):
        read_json(path)
