"""sim.inputs keeps what it parsed, by the text: the same text gives an equal, independent value, an
error is raised anew every time (naming the source of that call), and no text is kept beyond its bound."""

import pytest
import yaml

from sim import inputs
from sim.config.files import DEFAULT_CONFIG_PATH
from sim.errors import ConfigError


def test_a_text_read_again_is_the_same_value_and_the_callers_own():
    text = DEFAULT_CONFIG_PATH.read_text()
    first, second = inputs.load_yaml(text, "a"), inputs.load_yaml(text, "b")
    assert first == second == yaml.safe_load(text)
    first["plant"]["m1"] = -1.0  # a caller that edits its value changes nobody else's
    assert inputs.load_yaml(text, "c") == yaml.safe_load(text)
    assert inputs.load_yaml(text, "c") is not inputs.load_yaml(text, "c")


def test_an_alias_stays_one_object_in_the_value_read_again():
    text = "base: &b {k: 1}\nfirst: *b\nsecond: *b\n"
    for _ in range(2):
        value = inputs.load_yaml(text, "x")
        assert value["first"] is value["second"] and value["first"] == {"k": 1}


def test_an_error_names_the_source_of_each_call():
    text = "a: 1\na: 2\n"
    for source in ("one.yaml", "two.yaml"):
        with pytest.raises(ConfigError, match=rf"^{source}: not valid YAML at line 2: key 'a' is given twice"):
            inputs.load_yaml(text, source)


def test_the_store_is_bounded(monkeypatch):
    monkeypatch.setattr(inputs, "_PARSED", {})
    for k in range(inputs._KEPT_DOCUMENTS + 5):
        assert inputs.load_yaml(f"k: {k}\n", "x") == {"k": k}
    assert 0 < len(inputs._PARSED) <= inputs._KEPT_DOCUMENTS
    long_text = "k: " + "x" * inputs._KEPT_TEXT + "\n"
    assert inputs.load_yaml(long_text, "x") == {"k": "x" * inputs._KEPT_TEXT}
    assert long_text not in inputs._PARSED
