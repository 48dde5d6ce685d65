"""Campaign requirements: what a run must satisfy to pass, read from YAML.

    requirements:
      parachute_commanded: true                  # the parachute must be commanded before the run ends
      chute_alpha_max_deg: 10.0                  # |alpha_true| at the parachute command <= this
      chute_mach_window: {min: 1.1, max: 2.6}    # true Mach at the parachute command inside
      siad_mach: {target: 5.0, tolerance: 0.05}  # |true Mach at the SIAD command - target| <= tolerance

All keys are optional, but at least one is required. Requirements judge truth
at the command steps (the deploy logic never sees truth; the campaign does).
A requirement on a command that was never issued fails.

Every requirement has an ID, which the campaign report quotes. Without one in the file it is
`REQ-<key>` (REQ-chute_alpha_max_deg, ...); a file names its own with the mapping form of a
requirement and an `id:` key (a letter or digit, then letters, digits and `_ . : / -`, at most
64 characters; distinct within the section):

    requirements:
      parachute_commanded: {required: true, id: PHX-CHUTE-1}
      chute_alpha_max_deg: {max: 10.0, measure: envelope, id: PHX-ALPHA-10}
      chute_mach_window: {min: 1.1, max: 2.6, id: PHX-MACH-WINDOW}
      siad_mach: {target: 5.0, tolerance: 0.05, id: SIAD-M5}

`chute_alpha_max_deg` judges, at the parachute command, either the instantaneous true
|alpha| (`measure: instantaneous`, the default and the scalar form) or the true oscillation
envelope, the harmonic amplitude of the pitch oscillation (`measure: envelope`;
CommandRecord.true_alpha_envelope, runs.csv column chute_true_envelope_deg). A command issued
while the oscillation passes through zero can see a small |alpha| inside a large envelope
(|alpha| 9.99 deg in an 11.9 deg envelope): the envelope is the stricter measure.

A failed run lists the keys of the requirements it failed (runs.csv column `failures`); the
report maps each key to its ID.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from ..errors import ConfigurationError
from .values import mapping, number, short, text

KEYS = ("parachute_commanded", "chute_alpha_max_deg", "chute_mach_window", "siad_mach")
MEASURES = ("instantaneous", "envelope")
# the runs.csv column each alpha measure reads
MEASURE_COLUMNS = {"instantaneous": "chute_true_alpha_deg", "envelope": "chute_true_envelope_deg"}
ID_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.:/-]{0,63}$")
ID_ACCEPTED = "a letter or digit, then letters, digits and _ . : / - (at most 64 characters)"


def default_id(name: str) -> str:
    """The ID of requirement NAME when the file names none."""
    return f"REQ-{name}"


@dataclass(frozen=True)
class Requirements:
    parachute_commanded: bool = True
    chute_alpha_max_deg: float | None = None
    chute_mach_min: float | None = None
    chute_mach_max: float | None = None
    siad_mach_target: float | None = None
    siad_mach_tolerance: float | None = None
    chute_alpha_measure: str = "instantaneous"  # MEASURES
    ids: tuple[tuple[str, str], ...] = ()  # (key, id) named in the file; the others: default_id

    def names(self) -> list[str]:
        """The keys of the requirements in force, in KEYS order."""
        active = {
            "parachute_commanded": self.parachute_commanded,
            "chute_alpha_max_deg": self.chute_alpha_max_deg is not None,
            "chute_mach_window": self.chute_mach_min is not None,
            "siad_mach": self.siad_mach_target is not None,
        }
        return [name for name in KEYS if active[name]]

    def id_of(self, name: str) -> str:
        return dict(self.ids).get(name, default_id(name))

    def text_of(self, name: str) -> str:
        if name == "parachute_commanded":
            return "parachute commanded before the end of the run"
        if name == "chute_alpha_max_deg":
            what = (
                "alpha envelope (true, harmonic amplitude)"
                if self.chute_alpha_measure == "envelope"
                else "|alpha_true|"
            )
            return f"{what} <= {self.chute_alpha_max_deg:g} deg at the parachute command"
        if name == "chute_mach_window":
            return f"true Mach in [{self.chute_mach_min:g}, {self.chute_mach_max:g}] at the parachute command"
        if name == "siad_mach":
            return (
                f"|true Mach - {self.siad_mach_target:g}| <= {self.siad_mach_tolerance:g} at the SIAD command"
            )
        raise KeyError(name)

    def describe(self) -> list[str]:
        """One line per requirement in force: `ID: what it demands`."""
        return [f"{self.id_of(n)}: {self.text_of(n)}" for n in self.names()]

    def items(self) -> list[dict]:
        """[{id, key, text}] of the requirements in force (the report's table)."""
        return [{"id": self.id_of(n), "key": n, "text": self.text_of(n)} for n in self.names()]

    @property
    def alpha_column(self) -> str:
        """The runs.csv column chute_alpha_max_deg judges (MEASURE_COLUMNS)."""
        return MEASURE_COLUMNS[self.chute_alpha_measure]

    def evaluate(self, row: dict) -> list[str]:
        """Failed requirements of one run, by key (empty: passed). row: an evaluate() row."""
        failures = []
        chute = row.get("chute_time_s") is not None
        if self.parachute_commanded and not chute:
            failures.append("parachute_commanded")
        if self.chute_alpha_max_deg is not None:
            alpha = row.get(self.alpha_column)
            if alpha is None or not alpha <= self.chute_alpha_max_deg:
                failures.append("chute_alpha_max_deg")
        if self.chute_mach_min is not None:
            mach = row.get("chute_true_mach")
            if mach is None or not self.chute_mach_min <= mach <= self.chute_mach_max:
                failures.append("chute_mach_window")
        if self.siad_mach_target is not None:
            mach = row.get("siad_true_mach")
            if mach is None or not abs(mach - self.siad_mach_target) <= self.siad_mach_tolerance:
                failures.append("siad_mach")
        return failures

    def to_dict(self) -> dict:
        """The `requirements` section that parses back to these requirements (mapping forms,
        every ID written out)."""
        out: dict = {}
        for name in self.names():
            if name == "parachute_commanded":
                out[name] = {"required": True}
            elif name == "chute_alpha_max_deg":
                out[name] = {"max": self.chute_alpha_max_deg, "measure": self.chute_alpha_measure}
            elif name == "chute_mach_window":
                out[name] = {"min": self.chute_mach_min, "max": self.chute_mach_max}
            else:
                out[name] = {"target": self.siad_mach_target, "tolerance": self.siad_mach_tolerance}
            out[name]["id"] = self.id_of(name)
        return out


def _requirement_id(value, key: str) -> str:
    if not isinstance(value, str) or not ID_PATTERN.match(value):
        raise ConfigurationError(f"{key}={short(value)}: accepted is an ID: {ID_ACCEPTED}")
    return value


def _form(value, key: str, fields: tuple[str, ...], required: tuple[str, ...], example: str) -> dict:
    """The mapping form of one requirement (FIELDS plus `id`), with its REQUIRED fields."""
    data = mapping(value, key, fields + ("id",))
    for name in required:
        if name not in data:
            raise ConfigurationError(f"{key}.{name}: missing; accepted is {example}")
    return data


def parse_requirements(value) -> Requirements:
    data = mapping(value, "requirements", KEYS)
    if not data:
        raise ConfigurationError(f"requirements: empty; accepted keys are {', '.join(KEYS)}")
    kwargs: dict = {"parachute_commanded": False}
    ids: dict[str, str] = {}

    def take_id(section: dict, name: str) -> None:
        if "id" in section:
            ids[name] = _requirement_id(section["id"], f"requirements.{name}.id")

    if "parachute_commanded" in data:
        key = "requirements.parachute_commanded"
        flag = data["parachute_commanded"]
        if isinstance(flag, dict):
            section = _form(flag, key, ("required",), ("required",), "{required: true, id: ID}")
            take_id(section, "parachute_commanded")
            flag, key = section["required"], f"{key}.required"
        if not isinstance(flag, bool):
            raise ConfigurationError(
                f"{key}={short(flag)}: accepted are true, false (or {{required: true, id: ID}})"
            )
        kwargs["parachute_commanded"] = flag
        if not flag:
            ids.pop("parachute_commanded", None)  # not in force: no requirement to name
    if "chute_alpha_max_deg" in data:
        key = "requirements.chute_alpha_max_deg"
        limit = data["chute_alpha_max_deg"]
        if isinstance(limit, dict):
            section = _form(
                limit,
                key,
                ("max", "measure"),
                ("max",),
                "{max: DEG, measure: instantaneous|envelope, id: ID}",
            )
            take_id(section, "chute_alpha_max_deg")
            if "measure" in section:
                kwargs["chute_alpha_measure"] = text(section["measure"], f"{key}.measure", MEASURES)
            limit, key = section["max"], f"{key}.max"
        kwargs["chute_alpha_max_deg"] = number(limit, key, 0.0, 90.0, low_open=True)
    if "chute_mach_window" in data:
        key = "requirements.chute_mach_window"
        window = _form(data["chute_mach_window"], key, ("min", "max"), ("min", "max"), "{min: M1, max: M2}")
        take_id(window, "chute_mach_window")
        low = number(window["min"], f"{key}.min", 0.0)
        high = number(window["max"], f"{key}.max", 0.0)
        if low > high:
            raise ConfigurationError(f"{key}: min={low:g} > max={high:g}; accepted is min <= max")
        kwargs["chute_mach_min"], kwargs["chute_mach_max"] = low, high
    if "siad_mach" in data:
        key = "requirements.siad_mach"
        siad = _form(
            data["siad_mach"],
            key,
            ("target", "tolerance"),
            ("target", "tolerance"),
            "{target: M, tolerance: DM}",
        )
        take_id(siad, "siad_mach")
        kwargs["siad_mach_target"] = number(siad["target"], f"{key}.target", 0.0, 10.0, low_open=True)
        kwargs["siad_mach_tolerance"] = number(siad["tolerance"], f"{key}.tolerance", 0.0)
    # only the IDs that differ from the default are kept, so equal requirements compare equal
    named = tuple((n, ids[n]) for n in KEYS if n in ids and ids[n] != default_id(n))
    requirements = Requirements(**kwargs, ids=named)
    seen: dict[str, str] = {}
    for name in requirements.names():
        rid = requirements.id_of(name)
        if rid in seen:
            raise ConfigurationError(
                f"requirements.{name}.id={rid}: also the ID of requirements.{seen[rid]}; "
                "accepted are distinct IDs"
            )
        seen[rid] = name
    return requirements
