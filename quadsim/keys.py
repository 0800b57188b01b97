"""What every config key means: name, type, default, unit, meaning, allowed values and kind.

One source: the dataclasses of :mod:`quadsim.params` and :mod:`quadsim.wind` themselves.

- type and default come from the dataclass fields (``quadsim.config.SECTIONS``);
- unit and meaning come from each field's trailing comment (and the comment lines that continue
  it), read from the source with :mod:`tokenize`. A comment that starts with a unit (``kg``, ``N s/m``,
  ``m/s^2``, ``deg``, ``km/h`` ...) followed by a comma, semicolon or parenthesis gives that unit; one
  that does not is a dimensionless number, a switch or a name (unit ``-``);
- allowed values come from the validation code: each field is given deliberately bad values (NaN,
  +-1e300, a string nobody uses) and the ``must be ...`` part of the ValueError it raises is the
  allowed set; a field that accepts all of them is described by its type;
- kind: ``paper reading`` for the keys of :data:`quadsim.readings.AMBIGUITIES` (a switch between
  readings of an ambiguous point of the paper, ``platform.pi`` among them), ``physical constant`` for
  ``quad.g``, ``parameter`` otherwise.

``quadsim config keys [--json]`` prints :func:`table`; ``docs/config-keys.md`` is :func:`markdown`
(``python -m quadsim.keys --write`` regenerates it; tests/test_keys.py checks it is up to date).
"""

from __future__ import annotations

import dataclasses
import inspect
import io
import math
import re
import textwrap
import tokenize
import typing
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

__all__ = ["KeyInfo", "markdown", "parse_comment", "table", "to_json"]

KINDS = ("parameter", "paper reading", "physical constant")
PHYSICAL_CONSTANTS = ("quad.g",)
DOC_PATH = Path(__file__).resolve().parent.parent / "docs" / "config-keys.md"

# A unit is SI base/derived symbols (and deg, km/h, ft), with powers, products by a space, quotients by /.
_SYM = r"(?:kg|km/h|rad|deg|Hz|ft|kt|m|s|N|1)(?:\^-?\d)?"
_UNIT = re.compile(rf"^({_SYM}(?:(?: |/){_SYM})*)(?=$|[,;(:]|\s)")


@dataclass(frozen=True, slots=True)
class KeyInfo:
    """One config key's documentation."""

    key: str  # dotted key, e.g. "quad.mass_kg"
    type: str  # "float" | "int" | "bool" | "str" | "list of 3 floats"
    default: Any  # the default value (lists for tuples), JSON-able
    unit: str  # SI unit, "deg"/"km/h" at the edges, or "-" (dimensionless, switch, name)
    meaning: str  # what it is, with the paper's equation or table
    allowed: str  # the values the validation accepts
    kind: str  # one of KINDS
    where: str = ""  # for a paper reading: where in the paper the ambiguity is

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def parse_comment(text: str) -> tuple[str, str]:
    """A field's comment -> (unit, meaning).

    >>> parse_comment("kg, m (Table 1)")
    ('kg', 'm (Table 1)')
    >>> parse_comment("N s/m, K_x, linear drag along world x (Eq. 10, Table 1)")
    ('N s/m', 'K_x, linear drag along world x (Eq. 10, Table 1)')
    >>> parse_comment("damping ratio")
    ('-', 'damping ratio')
    """
    text = " ".join(text.split())
    m = _UNIT.match(text)
    if not m:
        return "-", text
    rest = text[m.end():].lstrip(",;: ").strip()
    return m.group(1), rest


def _comments(cls: type) -> dict[str, str]:
    """Field name -> its trailing comment plus continuation comment lines, from the class source."""
    src = textwrap.dedent(inspect.getsource(cls))
    names = {f.name for f in dataclasses.fields(cls)}
    out: dict[str, str] = {}
    current: str | None = None
    line_of_field: dict[int, str] = {}
    for tok in tokenize.generate_tokens(io.StringIO(src).readline):
        at_field = tok.type == tokenize.NAME and tok.start[1] == 4 and tok.string in names
        if at_field and tok.start[0] not in line_of_field:
            line_of_field[tok.start[0]] = tok.string
            current = tok.string
        elif tok.type == tokenize.COMMENT:
            body = tok.string.lstrip("#").strip()
            if tok.start[0] in line_of_field:  # trailing comment on the field's line
                out[line_of_field[tok.start[0]]] = body
            elif current is not None and current in out and tok.start[1] == 4:  # a continuation line
                out[current] += " " + body
        elif tok.type == tokenize.NAME and tok.start[1] == 4 and tok.string == "def":
            current = None  # methods: comments there do not belong to a field
    return out


def _type_name(t: Any) -> str:
    if t in (bool, int, float, str):
        return t.__name__
    args = typing.get_args(t)
    if typing.get_origin(t) is tuple and args:
        return f"list of {len(args)} {args[0].__name__}s"
    return str(t)  # pragma: no cover - every field type is one of the above


def _probes(t: Any) -> list[Any]:
    nan = math.nan
    if t is bool:
        return ["not-a-bool"]
    if t is str:
        return ["\x00no such value"]
    if t is int:
        return [-1, 2**64]
    if t is float:
        return [nan, 1e300, -1e300]
    return [(nan, 0.0, 0.0)]


def _allowed(section: str, cls: type, name: str, t: Any) -> str:
    """The 'must be ...' texts the validation gives for bad values, or the type's description."""
    from quadsim import config

    prefix = f"{section}.{name} = "
    found: list[str] = []
    for bad in _probes(t):
        try:
            cls(**{name: bad})
        except ValueError as e:
            msg = str(e)
            if msg.startswith(prefix) and ": must be " in msg:
                text = msg.split(": must be ", 1)[1]
                if text not in found:
                    found.append(text)
    return "; ".join(found) if found else config._allowed(t)


def _jsonable(v: Any) -> Any:
    return list(v) if isinstance(v, tuple) else v


@lru_cache(maxsize=1)
def _build() -> tuple[KeyInfo, ...]:
    from quadsim import config
    from quadsim.readings import AMBIGUITIES

    readings = {a.key: a.where for a in AMBIGUITIES}
    rows = []
    for section, cls in config.SECTIONS.items():
        comments = _comments(cls)
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            key = f"{section}.{f.name}"
            t = hints[f.name]
            unit, meaning = parse_comment(comments.get(f.name, ""))
            if t in (bool, str):
                unit = "-"  # a switch or a name has no unit, whatever its comment starts with
            kind = ("paper reading" if key in readings else
                    "physical constant" if key in PHYSICAL_CONSTANTS else "parameter")
            rows.append(KeyInfo(key=key, type=_type_name(t), default=_jsonable(f.default), unit=unit,
                                meaning=meaning, allowed=_allowed(section, cls, f.name, t), kind=kind,
                                where=readings.get(key, "")))
    return tuple(rows)


def table() -> tuple[KeyInfo, ...]:
    """Every config key, in ``quadsim.config.KEYS`` order."""
    return _build()


def by_key() -> dict[str, KeyInfo]:
    return {k.key: k for k in _build()}


def unit_of(key: str) -> str:
    """The unit of a dotted key ('-' when dimensionless); KeyError for an unknown key."""
    return by_key()[key].unit


def label(key: str) -> str:
    """An axis label: ``platform.speed_kmh [km/h]`` (no brackets for '-')."""
    u = unit_of(key) if key in by_key() else "-"
    return key if u == "-" else f"{key} [{u}]"


def to_json() -> list[dict[str, Any]]:
    return [k.as_dict() for k in _build()]


def _show(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list):
        return "[" + ", ".join(_show(x) for x in v) + "]"
    return repr(v)


def text_table() -> str:
    """A plain-text table for the terminal: key, default, unit, kind, meaning; allowed on its own line."""
    rows = _build()
    wk = max(len(r.key) for r in rows)
    wd = max(len(_show(r.default)) for r in rows)
    wu = max(len(r.unit) for r in rows)
    lines = [f"{'key':<{wk}}  {'default':<{wd}}  {'unit':<{wu}}  meaning"]
    for r in rows:
        tag = f"[{r.kind}: {r.where}] " if r.kind == "paper reading" else (
            f"[{r.kind}] " if r.kind != "parameter" else "")
        lines.append(f"{r.key:<{wk}}  {_show(r.default):<{wd}}  {r.unit:<{wu}}  {tag}{r.meaning}")
        lines.append(f"{'':<{wk}}  {'':<{wd}}  {'':<{wu}}  allowed: {r.allowed}")
    return "\n".join(lines) + "\n"


def _md(s: str) -> str:
    return s.replace("|", "\\|")


def markdown() -> str:
    """docs/config-keys.md."""
    out = ["# Config keys", "",
           "Generated by `python -m quadsim.keys --write` from the parameter dataclasses (quadsim/params.py,",
           "quadsim/wind.py): the unit and meaning are each field's comment, the allowed values what its",
           "validation accepts. `quadsim config keys` prints the same table (`--json` for a list of objects).",
           "tests/test_keys.py fails when this file is out of date.", "",
           "Units are SI; `-` is a dimensionless number, a switch or a name. Kind `paper reading` marks a",
           "switch between readings of an ambiguous point of the paper (docs/paper-notes.md; `platform.pi`",
           "is the paper's `pi = 3.14`), `physical constant` a constant of nature you should rarely set.", ""]
    for section in dict.fromkeys(r.key.split(".")[0] for r in _build()):
        out += [f"## [{section}]", "", "| key | type | default | unit | meaning | allowed | kind |",
                "|---|---|---|---|---|---|---|"]
        for r in _build():
            if r.key.split(".")[0] != section:
                continue
            kind = f"{r.kind} ({r.where})" if r.where else r.kind
            out.append(f"| `{r.key}` | {r.type} | `{_md(_show(r.default))}` | {_md(r.unit)} | {_md(r.meaning)} | "
                       f"{_md(r.allowed)} | {kind} |")
        out.append("")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    import sys

    from quadsim.atomic import atomic_write

    args = sys.argv[1:] if argv is None else argv
    if args == ["--write"]:
        with atomic_write(DOC_PATH) as f:
            f.write(markdown())
        return 0
    sys.stdout.write(markdown())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
