"""`rotorfdi --help` and every subcommand's help are byte-identical to the stored texts
(tests/help_texts.py writes them; the stored set was taken before the house restructure)."""

import pytest

from help_texts import HELP_DIR, help_texts

TEXTS = help_texts()


def test_every_stored_help_text_still_has_a_command():
    stored = {p.name for p in HELP_DIR.glob("*.txt")}
    assert stored, f"no stored help texts in {HELP_DIR}"
    assert stored == set(TEXTS), f"commands added or gone: {sorted(stored ^ set(TEXTS))}"


@pytest.mark.parametrize("name", sorted(TEXTS))
def test_help_text_is_unchanged(name):
    assert TEXTS[name] == (HELP_DIR / name).read_text(encoding="utf-8")
