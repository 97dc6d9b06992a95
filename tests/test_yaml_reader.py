"""spec/yaml_reader: libyaml's C path and PyYAML's pure-Python loader read every text alike.

Both give the same (data, line map), or both refuse with the same message: over every YAML
file of the repository (the example specs, their maps, the bad specs of tests/data), over the
benchmark's generated specs, and over texts hypothesis makes from spec-like pieces and from
the example specs with characters inserted, deleted and copied. The C path is taken for plain
specs (otherwise this would compare the pure-Python loader with itself)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pinstt_cli.errors import SpecError
from pinstt_cli.spec import yaml_reader as yr

ROOT = Path(__file__).resolve().parent.parent


def _text(path: Path) -> str | None:
    """The file's text, or None when it is not UTF-8 (refused before any YAML is parsed:
    tests/data's bad encodings, whose refusal tests/test_spec*.py check)."""
    try:
        return path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError:
        return None


FILES = sorted(
    p
    for p in ROOT.rglob("*.yaml")
    if not {".venv", "runs", ".hypothesis"} & set(p.relative_to(ROOT).parts)
    and _text(p) is not None
)
EXAMPLES = sorted((ROOT / "specs").glob("*.yaml"))


def outcome(parse, text: str) -> tuple:
    """What ``parse`` makes of ``text``: its (data, lines) as repr (a NaN equals itself
    there), or the refusal's message; any other exception by type and text."""
    try:
        return ("ok", repr(parse(text, "spec.yaml")))
    except SpecError as exc:
        return ("refused", str(exc))
    except Exception as exc:  # noqa: BLE001 - compared, not hidden
        return ("raised", type(exc).__name__, str(exc))


def same(text: str) -> None:
    assert outcome(yr.parse_yaml, text) == outcome(yr.parse_yaml_python, text), text


def test_the_c_path_is_taken_for_the_example_specs() -> None:
    if yr._CLoader is None:  # pragma: no cover - PyYAML without libyaml
        pytest.skip("PyYAML has no libyaml here")
    for p in EXAMPLES:
        assert yr._c_loader(p.read_text(encoding="utf-8")) is not None, p


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_yaml_file_of_the_repository_reads_alike(path: Path) -> None:
    same(_text(path))


def test_the_benchmarks_generated_specs_read_alike(tmp_path: Path) -> None:
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        import batch as bench
    finally:
        sys.path.pop(0)
    for p in bench.generate(tmp_path, 24):
        text = p.read_text(encoding="utf-8")
        assert yr._c_loader(text) is not None or yr._CLoader is None
        same(text)


@pytest.mark.parametrize(
    "text",
    [
        "a: 1\na: 2\n",  # a duplicate key
        "a: &x [*x]\n",  # a recursive alias
        "a: &a [1,1,1,1,1,1,1,1,1]\nb: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]\n"
        "c: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]\nd: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]\n"
        "e: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d]\nf: [*e,*e,*e,*e,*e,*e,*e,*e,*e]\n",  # a bomb
        "a: [1, 2\n",  # unclosed
        "a:\n  - 1\n b: 2\n",  # bad indentation
        "- 1\n- 2\n",  # not a mapping
        "",  # empty
        "a: 1\n---\nb: 2\n",  # two documents
        "a: *nope\n",  # an undefined alias
        "a: &x 1\nb: &x 2\n",  # a duplicate anchor
        "a:\n\t- 1\n",  # a tab
        "\ufeffa: 1\n",  # a BOM
        "a: 1\r\nb: 2\r\n",  # CRLF
        "a: \x85b\n",  # NEL
        "a: !!python/object:os.system x\n",  # a tag
        "a: [1, ? b]\n",  # a complex key in a flow sequence
        "a: |8#\n",  # a block scalar header
        "a:\n  !\n",  # an empty non-specific tag
        "a: " + "[" * 80 + "]" * 80 + "\n",  # nested deeper than the C path takes
        "a: 1e-3\nb: 0x1F\nc: .inf\nd: 1_000\ne: 2001-12-14\nf: ~\n",  # the resolvers
    ],
)
def test_bad_and_odd_texts_read_alike(text: str) -> None:
    same(text)


@pytest.mark.parametrize(
    "text, words",
    [
        ("a: 1\nb: !!float xyz\n", "spec.yaml:2: invalid YAML: !!float cannot be made of 'xyz'"),
        ("a:\n  - !!int 1.5x\n", "spec.yaml:2: invalid YAML: !!int cannot be made of '1.5x'"),
        ("a: !!timestamp 2001-99-99\n", "spec.yaml:1: invalid YAML: !!timestamp cannot be made"),
    ],
)
def test_a_value_its_tag_cannot_make_is_refused_at_its_line(text: str, words: str) -> None:
    with pytest.raises(SpecError) as exc:  # was a ValueError out of PyYAML (exit 70)
        yr.parse_yaml(text, "spec.yaml")
    assert str(exc.value).startswith(words)
    same(text)


PIECES = st.sampled_from(
    list(" \n:-[]{},#&*|>'\".0123456789eE+_abxyz~%@`")
    + [": ", "- ", "\n  ", "\n- ", "&a ", "*a", "!!str ", "? ", "---\n", "...\n", "<<: *a\n",
       "%YAML 1.1\n", "\\", "0x1F", "0o17", "1_000", ".inf", ".NaN", "1e3", "1.5e-3", "yes",
       "~", "null", "2001-12-14", "1:20", "|-\n  x\n", ">+\n  y\n", "{a: 1, b: [2, 3]}",
       "'it''s'", '"a\\tb\\u0041"', "a:b", "[a: 1]", "\t", "\r\n", "\ufeff", "\x85", "é"]
)  # fmt: skip
FUZZ = settings(
    max_examples=300, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)


@FUZZ
@given(st.lists(PIECES, min_size=1, max_size=30), st.booleans())
def test_generated_texts_read_alike(pieces: list[str], nested: bool) -> None:
    same(("a:\n  " if nested else "") + "".join(pieces))


@settings(FUZZ, max_examples=200)
@given(
    st.sampled_from(EXAMPLES),
    st.lists(
        st.tuples(
            st.sampled_from(["insert", "delete", "copy"]), st.floats(0, 1), st.floats(0, 1), PIECES
        ),  # fmt: skip
        min_size=1,
        max_size=4,
    ),
)
def test_edited_example_specs_read_alike(path: Path, edits: list) -> None:
    text = path.read_text(encoding="utf-8")
    for op, u, v, piece in edits:
        p, q = int(u * len(text)), int(v * len(text))
        if op == "insert":
            text = text[:p] + piece + text[p:]
        elif op == "delete":
            text = text[:p] + text[p + 1 + q % 5 :]
        else:
            text = text[:p] + text[q : q + 1 + p % 30] + text[p:]
    same(text)
