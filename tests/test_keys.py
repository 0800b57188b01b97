"""quadsim.keys: every config key documented from one source (the dataclasses), and the CLI/doc views."""

from __future__ import annotations

import json
import re

import pytest

from quadsim import config, keys
from quadsim.cli import main
from quadsim.readings import AMBIGUITIES

# The unit a key's name promises by its suffix (the naming rule of params.py), checked against the
# unit parsed from the field's comment: two independent spellings of the same fact.
SUFFIX_UNITS = {"_kg": "kg", "_m": "m", "_s": "s", "_kmh": "km/h", "_deg": "deg", "_mps": "m/s",
                "_mps2": "m/s^2", "_radps": "rad/s", "_n": "N", "_nm": "N m"}
NOT_A_SUFFIX = {"control.omega_s", "control.zeta_s"}  # "_s" is the secondary (attitude) loop there


def test_every_key_has_unit_and_meaning():
    rows = keys.by_key()
    assert list(rows) == list(config.KEYS)  # every key, in the config's order, nothing extra
    for k, r in rows.items():
        assert r.unit, k  # a unit or "-"
        assert r.meaning.strip(), f"{k}: no meaning (add a trailing comment to its field)"
        assert r.allowed.strip(), k
        assert r.kind in keys.KINDS, k
        assert r.type in ("float", "int", "bool", "str", "list of 3 floats"), k


def test_units_agree_with_key_suffixes():
    checked = 0
    for k, r in keys.by_key().items():
        name = k.split(".", 1)[1]
        if k in NOT_A_SUFFIX:
            continue
        for suffix, unit in SUFFIX_UNITS.items():
            if name.endswith(suffix):
                assert r.unit == unit, f"{k}: comment gives unit {r.unit!r}, the name says {unit!r}"
                checked += 1
    assert checked >= 30  # most numeric keys carry a unit suffix


def test_allowed_values_come_from_the_validation():
    rows = keys.by_key()
    # the string switches list exactly the choices the dataclass accepts
    from quadsim.params import LAWS, PATHS
    from quadsim.wind import TURBULENCE_LEVELS
    assert rows["guidance.law"].allowed == "one of " + " | ".join(LAWS)
    assert rows["platform.path"].allowed == "one of " + " | ".join(PATHS)
    assert rows["wind.turbulence"].allowed == "one of " + " | ".join(TURBULENCE_LEVELS)
    assert rows["quad.mass_kg"].allowed == "a finite number > 0"
    assert rows["quad.kx"].allowed == "a finite number >= 0"
    assert "180" in rows["control.tilt_max_deg"].allowed  # the upper bound found by the +1e300 probe
    assert rows["control.gravity_ff"].allowed == "true or false"
    # every listed string choice passes the key's own check (a choice may need another key, as
    # platform.path = "table" needs platform.table_csv), and a value outside it is refused
    for k, r in rows.items():
        if r.type == "str" and r.allowed.startswith("one of "):
            for choice in r.allowed[len("one of "):].split(" | "):
                try:
                    config.build({k: choice})
                except config.ConfigError as e:
                    assert "must be one of" not in str(e), e
            with pytest.raises(config.ConfigError, match=f"{k} = 'no-such-choice': must be one of"):
                config.build({k: "no-such-choice"})


def test_kinds():
    rows = keys.by_key()
    assert rows["platform.pi"].kind == "paper reading"
    assert rows["quad.g"].kind == "physical constant"
    assert rows["quad.mass_kg"].kind == "parameter"
    for a in AMBIGUITIES:
        assert rows[a.key].kind == "paper reading" and rows[a.key].where == a.where


def test_parse_comment():
    assert keys.parse_comment("N m s^2, drag factor") == ("N m s^2", "drag factor")
    assert keys.parse_comment("m/s per component (Sec. 8)") == ("m/s", "per component (Sec. 8)")
    assert keys.parse_comment("seed of the run") == ("-", "seed of the run")  # "s" only as a whole word
    assert keys.parse_comment("deg from +x towards +y") == ("deg", "from +x towards +y")


def test_label_has_unit():
    assert keys.label("platform.speed_kmh") == "platform.speed_kmh [km/h]"
    assert keys.label("guidance.law") == "guidance.law"


def test_cli_json(capsys):
    assert main(["config", "keys", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [d["key"] for d in data] == list(config.KEYS)
    for d in data:
        assert {"key", "type", "default", "unit", "meaning", "allowed", "kind"} <= set(d)
    defaults = config.to_flat(config.build())
    assert all(d["default"] == defaults[d["key"]] for d in data)


def test_cli_table(capsys):
    assert main(["config", "keys"]) == 0
    out = capsys.readouterr().out
    line = next(li for li in out.splitlines() if li.startswith("platform.track_rho_m"))
    assert re.search(r"\bm\b", line) and "circle" in line


def test_doc_up_to_date():
    assert keys.DOC_PATH.read_text() == keys.markdown(), "run: python -m quadsim.keys --write"
