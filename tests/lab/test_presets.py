"""The one parser of ``--variant``: presets, compositions and their errors (DESIGN section 6)."""

from __future__ import annotations

import pytest

from host.errors import UsageError
from host.lab.presets import DEFAULT_PRESET, MAX_NAME, canonical, parse_variant, presets
from protocol.features import BY_NAME


def test_a_removed_idea_takes_what_is_built_on_it_along() -> None:
    default = parse_variant("default").features
    gone = default - parse_variant("default-untried").features
    assert "untried" in gone
    # Whatever else left needs untried and has no other way to meet it.
    for name in gone - {"untried"}:
        assert any("untried" in need.split("|") for need in BY_NAME[name].needs), name
    assert parse_variant(canonical("default-untried")).features == default - gone


def test_a_feature_removed_along_may_be_named_again() -> None:
    assert parse_variant("memory_v3-untried-ahead") == parse_variant("memory_v3-ahead-untried") \
        == parse_variant("memory_v3-untried")


@pytest.mark.parametrize(("text", "words"), [
    ("paper-ban", ["'ban' is not in 'paper'", "nothing to remove"]),
    ("paper+hold", ["hold", "needs"]),
    ("paper+nosuch", ["'nosuch' is not a feature", "allowed features: forward"]),
    ("best", ["variant 'best'"]),
])
def test_a_bad_composition_is_one_clear_error(text: str, words: list[str]) -> None:
    with pytest.raises(UsageError) as err:
        parse_variant(text)
    assert all(w in str(err.value) for w in words), str(err.value)


def test_the_default_is_a_published_preset_and_names_are_short() -> None:
    names = [p.name for p in presets()]
    assert DEFAULT_PRESET in names and canonical("default") == DEFAULT_PRESET
    assert max(len(n) for n in names) <= MAX_NAME
