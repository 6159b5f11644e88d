"""What-if sweeps: variants of one scenario over the cross product of parameter values.

A setting is ``dotted.path=v1,v2,...`` (``communication.t_delay_s=0,10,25``, ``vehicles.0.v_max_mps=24,28``,
``vehicles.*.buffer_mbit=50,100`` for every vehicle): the path walks the scenario's mapping (its ENU
form, planner.scenario.files.enu_form, so a geographic scenario sweeps as converted), a number picks a
list item and ``*`` every item; each value is read as JSON (a number, ``true``, a quoted string), else
kept as text (commas inside brackets or quotes do not split: ``safety_distance_m=[40,40,40],[60,60,60]``).
The members are the cross product of every setting's values, each validated against the schema as a
whole scenario: a bad value is refused before anything runs, naming the setting and the member (the
checks over the terrain run on the base scenario before the sweep, and on each member in its run).
"""

from __future__ import annotations

import copy
import itertools
import json
from dataclasses import dataclass

from planner.scenario.files import enu_form
from planner.scenario.schema import Scenario, ScenarioError, parse_scenario


@dataclass(frozen=True)
class Setting:
    path: tuple[str, ...]
    values: tuple

    @property
    def name(self) -> str:
        return ".".join(self.path)


def parse_setting(text: str) -> Setting:
    """``dotted.path=v1,v2`` as a :class:`Setting` (ScenarioError naming the text if malformed)."""
    key, sep, values = text.partition("=")
    path = tuple(p for p in key.strip().split(".") if p)
    if not sep or not path or not values.strip():
        raise ScenarioError(f"--set {text!r}: write a setting as dotted.path=value1,value2 "
                            "(e.g. communication.t_delay_s=0,10,25)")
    parsed = []
    for raw in _split(values):
        raw = raw.strip()
        try:
            parsed.append(json.loads(raw))
        except json.JSONDecodeError:
            parsed.append(raw)
    return Setting(path, tuple(parsed))


def _split(values: str) -> list[str]:
    """Split on the commas outside brackets and quotes: ``[40,40,40],[60,60,60]`` is two values."""
    out, depth, quote, current = [], 0, None, ""
    for ch in values:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append(current)
            current = ""
            continue
        current += ch
    return out + [current]


def _assign(node, path: tuple[str, ...], value, name: str) -> None:
    head, rest = path[0], path[1:]
    if isinstance(node, list):
        targets = range(len(node)) if head == "*" else [_index(head, len(node), name)]
        for i in targets:
            if rest:
                _assign(node[i], rest, value, name)
            else:
                node[i] = value
        return
    if not isinstance(node, dict) or head == "*":
        raise ScenarioError(f"--set {name}: {head!r} does not name a field here", field=name)
    if not rest:
        node[head] = value
        return
    if head not in node or node[head] is None:
        raise ScenarioError(f"--set {name}: the scenario has no {head!r} to set a field of", field=name)
    _assign(node[head], rest, value, name)


def _index(text: str, length: int, name: str) -> int:
    if not text.isdigit() or int(text) >= length:
        raise ScenarioError(f"--set {name}: {text!r} is not an index of a list of {length}", field=name)
    return int(text)


def members(scenario: Scenario, settings: list[Setting]) -> list[tuple[dict, Scenario]]:
    """(the member's parameters {setting name: value}, its scenario) for the cross product of the
    settings, in order (the last setting varies fastest). Each member scenario is named
    ``<name>-m<k>``."""
    if not settings:
        raise ScenarioError("a sweep needs at least one --set")
    names = [s.name for s in settings]
    if len(set(names)) != len(names):
        raise ScenarioError(f"--set names a parameter twice: {names}")
    base = enu_form(scenario)
    out = []
    for k, values in enumerate(itertools.product(*(s.values for s in settings))):
        data = copy.deepcopy(base)
        for setting, value in zip(settings, values):
            _assign(data, setting.path, value, setting.name)
        data["name"] = f"{scenario.name}-m{k}"
        params = dict(zip(names, values))
        try:
            member = parse_scenario(data)
        except ScenarioError as exc:
            raise ScenarioError(f"sweep member {k} ({', '.join(f'{n}={v!r}' for n, v in params.items())}): "
                                f"{exc.message}", field=exc.field, value=exc.value) from None
        out.append((params, member))
    return out
