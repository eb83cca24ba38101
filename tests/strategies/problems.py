"""Hostile problems: a valid generated problem with one thing changed.

Random schema data rarely gets past validation, so the fuzzing starts from what the
problem generators make (services/planner/problems) and changes one thing:

* `non-finite`: a number becomes NaN, +inf or -inf (always refused, naming the field);
* `magnitude`: a number becomes huge or tiny (1e308, 5e-324, 2**64, -0.0, ...);
* `deep-list`: a value becomes a list nested up to 100,000 deep (written as text, since
  json.dumps would recurse);
* `long-list`: a list (bodies, shapes, regions, goal, arm, ...) repeated past its cap, or
  emptied;
* `unicode`: a string (a name, a reference, a dict key) becomes arbitrary text, lone
  surrogates included;
* `duplicate`: a body, link, region or goal literal appears twice (a duplicated body or
  link is always refused);
* `missing`: a referenced body, region or link is removed, or a reference renamed to
  nothing, or a required key dropped;
* `wrong-type`: a value becomes null, a string, an object or a boolean.

`mutants()` draws `Mutant`s; `judge(mutant, status, text)` says why a service's answer
breaks the contract (None when it holds): never a 5xx; a 4xx is strict JSON with a
`detail` that names the field (a validation error's `loc`, or a one-line message); a
2xx only for a mutant that is not always refused. The tests (tests/services/test_fuzz.py)
and the bench (bench/fuzz.py) share both, so they hold the services to one contract.

This module lives under tests/ because it needs hypothesis, a dev dependency no service
may import, and generators from services/, which shared/ may not import; the bench runs
from a checkout with the dev extras, as the tests do.
"""

from __future__ import annotations

import copy
import functools
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from hypothesis import strategies as st

from shared.schemas.limits import MAX_ARM_JOINTS, MAX_BODIES, MAX_GOAL, MAX_PART_SHAPES

Path = tuple[str | int, ...]

BASES = (("table-to-fridge", 0), ("table-to-fridge", 1), ("fridge-to-fridge", 0))
KINDS = (
    "non-finite",
    "magnitude",
    "deep-list",
    "long-list",
    "unicode",
    "duplicate",
    "missing",
    "wrong-type",
)
NON_FINITE = (math.nan, math.inf, -math.inf)
MAGNITUDES = (1e308, -1e308, 1e-308, 5e-324, -0.0, 0.0, 1e6, 1e9, 2**53 + 1, 2**63, 2**64, 10**30)
DEEP = "\u0000deep\u0000"  # stands in for a nested list until the body is written


@functools.cache
def _base(problem_set: str, seed: int) -> str:
    from services.planner.problems import generate_problem

    return generate_problem(problem_set, seed).model_dump_json()


def base_problem(problem_set: str, seed: int) -> dict:
    """The generated problem as JSON data (a fresh copy each call)."""
    return json.loads(_base(problem_set, seed))


@dataclass(frozen=True)
class Mutant:
    """A problem with one thing changed: what, where, and whether every service must
    refuse it. `problem` is JSON data that may hold NaN and infinities; `body` writes it."""

    problem: dict
    kind: str
    path: Path
    must_refuse: bool
    depth: int = 0  # deep-list: how deep the list at `path` is nested

    def dumps(self, wrap: dict | None = None) -> bytes:
        """The request body: the problem under `wrap`'s "problem" key (or alone), NaN and
        Infinity written as Python's json writes them."""
        body = {**wrap, "problem": self.problem} if wrap is not None else self.problem
        text = json.dumps(body, allow_nan=True)
        if self.depth:
            text = text.replace(json.dumps(DEEP), "[" * self.depth + "0" + "]" * self.depth)
        return text.encode("utf-8", "surrogatepass")

    def describe(self) -> str:
        where = ".".join(str(p) for p in self.path)
        return f"{self.kind} at {where or '(root)'}"


def _walk(node: Any, path: Path = ()) -> list[tuple[Path, Any]]:
    """Every (path, value) below `node`, containers included."""
    out = [(path, node)]
    if isinstance(node, dict):
        for key, value in node.items():
            out += _walk(value, (*path, key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            out += _walk(value, (*path, i))
    return out


@functools.cache
def _paths(problem_set: str, seed: int) -> dict[str, tuple[Path, ...]]:
    """The base problem's paths by what they hold."""
    nodes = _walk(base_problem(problem_set, seed))
    numbers = tuple(p for p, v in nodes if isinstance(v, int | float) and not isinstance(v, bool))
    strings = tuple(p for p, v in nodes if isinstance(v, str))
    lists = tuple(p for p, v in nodes if isinstance(v, list) and v)
    keyed = tuple(p for p, v in nodes if isinstance(v, dict) and v)
    return {
        "numbers": numbers,
        "strings": strings,
        "lists": lists,
        "dicts": keyed,
        "all": tuple(p for p, _ in nodes if p),
    }


def _get(node: Any, path: Path) -> Any:
    for part in path:
        node = node[part]
    return node


def _set(node: Any, path: Path, value: Any) -> None:
    _get(node, path[:-1])[path[-1]] = value


# Lists whose cap the schema enforces, and a length past it.
_CAPPED = {
    ("scene", "bodies"): MAX_BODIES,
    ("goal",): MAX_GOAL,
    ("scene", "robot", "arm"): MAX_ARM_JOINTS,
}


def _is_capped(path: Path) -> bool:
    if path in _CAPPED:
        return True
    return len(path) >= 2 and path[-1] == "shapes"  # per body or link: MAX_PART_SHAPES


texts = st.one_of(
    st.text(max_size=80),
    st.text(st.characters(codec="utf-8"), min_size=1, max_size=200),
    st.sampled_from(["", " ", "\ud800", "fridge1::", "::", "é", "名前", "a" * 65, "x\x00y"]),
)


@st.composite
def mutants(draw: st.DrawFn, kinds: tuple[str, ...] = KINDS) -> Mutant:
    """A base problem with one mutation of one of `kinds`."""
    base = draw(st.sampled_from(BASES))
    problem = base_problem(*base)
    paths = _paths(*base)
    kind = draw(st.sampled_from(kinds))
    if kind == "non-finite":
        path = draw(st.sampled_from(paths["numbers"]))
        _set(problem, path, draw(st.sampled_from(NON_FINITE)))
        return Mutant(problem, kind, path, must_refuse=True)
    if kind == "magnitude":
        path = draw(st.sampled_from(paths["numbers"]))
        _set(problem, path, draw(st.sampled_from(MAGNITUDES)))
        return Mutant(problem, kind, path, must_refuse=False)
    if kind == "deep-list":
        path = draw(st.sampled_from(paths["all"]))
        depth = draw(st.sampled_from([2, 10, 100, 900, 1100, 10_000, 100_000]))
        _set(problem, path, DEEP)
        return Mutant(problem, kind, path, must_refuse=False, depth=depth)
    if kind == "long-list":
        path = draw(st.sampled_from(paths["lists"]))
        items = _get(problem, path)
        length = draw(st.sampled_from([0, MAX_PART_SHAPES + 1, 300, 2000]))
        _set(problem, path, [copy.deepcopy(items[i % len(items)]) for i in range(length)])
        refused = length > 0 and _is_capped(path)
        return Mutant(problem, kind, path, must_refuse=refused)
    if kind == "unicode":
        if draw(st.booleans()):
            path = draw(st.sampled_from(paths["strings"]))
            _set(problem, path, draw(texts))
        else:  # a dict key: an asset parameter, a pose's field, ...
            path = draw(st.sampled_from(paths["dicts"]))
            node = _get(problem, path)
            key = draw(st.sampled_from(sorted(node)))
            node[draw(texts)] = node.pop(key)
            path = (*path, key)
        return Mutant(problem, kind, path, must_refuse=False)
    if kind == "duplicate":
        return _duplicate(draw, problem)
    if kind == "missing":
        return _missing(draw, problem, paths)
    path = draw(st.sampled_from(paths["all"]))
    _set(problem, path, draw(st.sampled_from([None, "1.0", {}, {"kind": "box"}, True, []])))
    return Mutant(problem, "wrong-type", path, must_refuse=False)


def _duplicate(draw: st.DrawFn, problem: dict) -> Mutant:
    scene = problem["scene"]
    with_links = [i for i, b in enumerate(scene["bodies"]) if b["links"]]
    what = draw(st.sampled_from(["body", "link", "region", "goal"]))
    if what == "body":
        i = draw(st.integers(0, len(scene["bodies"]) - 1))
        scene["bodies"].append(copy.deepcopy(scene["bodies"][i]))
        return Mutant(problem, "duplicate", ("scene", "bodies", i), must_refuse=True)
    if what == "link" and with_links:
        i = draw(st.sampled_from(with_links))
        links = scene["bodies"][i]["links"]
        links.append(copy.deepcopy(links[0]))
        return Mutant(problem, "duplicate", ("scene", "bodies", i, "links"), must_refuse=True)
    if what == "region":
        i = draw(st.integers(0, len(scene["regions"]) - 1))
        scene["regions"].append(copy.deepcopy(scene["regions"][i]))
        return Mutant(problem, "duplicate", ("scene", "regions", i), must_refuse=False)
    problem["goal"].append(copy.deepcopy(problem["goal"][0]))
    return Mutant(problem, "duplicate", ("goal", 0), must_refuse=False)


def _missing(draw: st.DrawFn, problem: dict, paths: dict[str, tuple[Path, ...]]) -> Mutant:
    scene = problem["scene"]
    what = draw(st.sampled_from(["body", "region", "region-body", "goal-arg", "parent", "key"]))
    if what == "body":  # a body a region (or the goal) refers to
        i = draw(st.integers(0, len(scene["bodies"]) - 1))
        name = scene["bodies"].pop(i)["name"]
        referred = any(r["body"] == name for r in scene["regions"])
        referred |= any(name in lit["args"] for lit in problem["goal"])
        return Mutant(problem, "missing", ("scene", "bodies", i), must_refuse=referred)
    if what == "region":
        i = draw(st.integers(0, len(scene["regions"]) - 1))
        name = scene["regions"].pop(i)["name"]
        referred = any(name in lit["args"] for lit in problem["goal"])
        return Mutant(problem, "missing", ("scene", "regions", i), must_refuse=referred)
    if what == "region-body":
        i = draw(st.integers(0, len(scene["regions"]) - 1))
        scene["regions"][i]["body"] = "nobody"
        return Mutant(problem, "missing", ("scene", "regions", i, "body"), must_refuse=True)
    if what == "goal-arg":
        j = draw(st.integers(0, 1))
        problem["goal"][0]["args"][j] = draw(st.sampled_from(["ghost1", "fridge9::space1", ""]))
        return Mutant(problem, "missing", ("goal", 0, "args", j), must_refuse=True)
    if what == "parent":
        for i, body in enumerate(scene["bodies"]):
            if body["links"]:
                body["links"][0]["parent"] = "nolink"
                path = ("scene", "bodies", i, "links", 0, "parent")
                return Mutant(problem, "missing", path, must_refuse=True)
    path = draw(st.sampled_from(paths["dicts"]))
    node = _get(problem, path)
    key = draw(st.sampled_from(sorted(node)))
    del node[key]
    return Mutant(problem, "missing", (*path, key), must_refuse=False)


# --- where they go ---------------------------------------------------------------------


def _plans(problem: dict) -> list[str]:
    """Plans naming the goal's object and region, so the scorer reaches its model."""
    try:
        obj, region = problem["goal"][0]["args"][:2]
    except (KeyError, IndexError, TypeError, ValueError):
        obj, region = "tomato1", "fridge1::space1"
    return [f"pick({obj}) place({obj}, {region})", f"pick({obj})"]


def _job(problem: dict) -> dict:
    return {"options": {"k": 10, "plan_seconds": 5, "max_seconds": 30}}


# service -> [(endpoint taking a problem, the rest of the request body)]
ENDPOINTS: dict[str, list[tuple[str, Callable[[dict], dict]]]] = {
    "renderer": [("/v1/render", lambda p: {})],
    "scorer": [("/v1/score", lambda p: {"plans": _plans(p)}), ("/v1/prepare", lambda p: {})],
    "planner": [("/v1/jobs", _job)],
}


# --- the contract ----------------------------------------------------------------------


def _strict_json(text: str) -> Any:
    def refuse(constant: str) -> Any:
        raise ValueError(f"{constant} in the body: not JSON")

    return json.loads(text, parse_constant=refuse)


def _names(loc: list, path: Path) -> bool:
    """Whether a validation error's `loc` runs through every part of `path`, in order
    (pydantic adds the union member's tag, `box`, and the body's wrapping)."""
    parts = iter(str(p) for p in loc)
    return all(str(want) in parts for want in path)


def judge(mutant: Mutant | None, status: int, text: str) -> str | None:
    """Why the answer breaks the contract, None if it holds. `mutant` None: any request
    (a schema-generated one): only the 5xx and the error body's form are judged."""
    if status >= 500:
        return f"server error {status}: {text[:300]}"
    if status < 400:
        if mutant is not None and mutant.must_refuse:
            return f"accepted ({status}) though it must be refused"
        return None
    try:
        body = _strict_json(text)
    except ValueError as err:
        return f"{status} whose body is not JSON ({err}): {text[:200]}"
    detail = body.get("detail") if isinstance(body, dict) else None
    if isinstance(detail, str):
        return None if detail.strip() else f"{status} with an empty detail"
    if not isinstance(detail, list) or not detail:
        return f"{status} whose detail names nothing: {text[:200]}"
    locs = [e.get("loc") for e in detail if isinstance(e, dict)]
    if not locs or not all(isinstance(loc, list) and loc for loc in locs):
        return f"{status} with an error that has no loc: {text[:200]}"
    non_finite = mutant is not None and mutant.kind == "non-finite"
    if non_finite and status == 422 and not any(_names(loc, mutant.path) for loc in locs):
        return f"422 names {locs[:3]}, not {mutant.describe()}"
    return None
