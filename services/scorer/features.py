"""A problem and its plans as token element lists: what the model's collate step reads.

Every token (a plan action, a goal literal, an init literal) is a list of elements, each
(kind, index): TEXT indexes the vocabulary, OBJECT the problem's object table, VALUE the
problem's value table. Objects with no image of their own (a fridge body: only its parts
are rendered) borrow the crops of their first storage space, then of their first door;
an object with neither gets the learned "no image" embedding (see docs/model.md).
"""

from __future__ import annotations

import contextlib
import itertools
from dataclasses import dataclass, field

import numpy as np

from services.scorer.values import CLEARED_VALUE_DIM, clearance_vector, value_vector
from shared.domain.door_arcs import pull_clearance, pulls_before, siblings
from shared.domain.literals import init_literals
from shared.schemas import Literal, Problem, TaskPlan, Value
from shared.schemas.io import SchemaError

PAD, TEXT, OBJECT, VALUE = 0, 1, 2, 3
PLAN, GOAL, INIT = 1, 2, 3  # token types (0 = padding)
# With `clearances`, a door with more siblings than this reads its clearance with them where
# the scene has them, whatever the plan pulled before (no Fridges body has more than 3 doors)
MAX_SIBLINGS = 3

Element = tuple[int, int]


class UnknownName(ValueError):
    """A plan names an object the problem does not have."""


class UnsupportedProblem(SchemaError):
    """The problem's inputs are not what the model was trained on (e.g. its camera preset
    gives another number of views per object): bad input for this model, refused as such
    (a 422 from the service, one line from the CLI)."""


@dataclass
class ProblemFeatures:
    key: str
    objects: list[str]  # the object table, in order of first appearance
    crops: np.ndarray  # (O, C, H, W, 3) uint8; zeros where has_image is False
    has_image: np.ndarray  # (O,) bool
    values: np.ndarray  # (V, CLEARED_VALUE_DIM) float32 (`values.value_vector`)
    goal: list[list[Element]]
    init: list[list[Element]]
    parents: bool = False  # a part's tokens carry its body too (see `part_body`)
    # With `plan_values`, a plan action's token carries its objects' values too: the value
    # indices of each object's own init literals (its pose, a door's angle and panel).
    plan_values: bool = False
    object_values: dict[str, list[int]] = field(default_factory=dict)
    # With `clearances`, a pull's token carries the value of its clearance given which of
    # its door's siblings the plan pulled before it: (door, those siblings) -> value index.
    pull_values: dict[tuple[str, frozenset[str]], int] = field(default_factory=dict)
    index: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.index = {name: i for i, name in enumerate(self.objects)}


class Vocabulary:
    def __init__(self, words: list[str]) -> None:
        self.words = list(words)
        self.ids = {w: i for i, w in enumerate(self.words)}
        self.unknown = self.ids.get("<unknown>", 0)

    def __call__(self, word: str) -> int:
        return self.ids.get(word, self.unknown)


def part_body(name: str, parents: bool) -> str | None:
    """With `parents`, the body a part (`fridge2::door1`) belongs to (`fridge2`), whose
    element joins the part's in a token; else None. A door's image alone does not say whose
    door it is; with its body beside it, the plan's `pull(fridge2::door1)` meets the goal's
    `fridge1::space1` through one shared element rather than through an `IsJointTo` init
    literal two attention hops away."""
    body, part, _ = name.partition("::")
    return body if parents and part else None


def part_elements(name: str, objects: dict[str, int], parents: bool) -> list[Element]:
    """The object elements a name contributes to a literal's token (see `part_body`),
    adding names to the object table as they first appear."""
    elements: list[Element] = [(OBJECT, objects.setdefault(name, len(objects)))]
    body = part_body(name, parents)
    if body is not None:
        elements.append((OBJECT, objects.setdefault(body, len(objects))))
    return elements


def _literal_tokens(
    literals: list[Literal],
    vocab: Vocabulary,
    objects: dict[str, int],
    values: list[np.ndarray],
    problem: Problem,
    parents: bool,
    owned: dict[str, list[int]] | None = None,
) -> list[list[Element]]:
    """Tokens of literals; `owned` collects, per object a literal is about (its first
    argument), the indices of the literal's values."""
    tokens = []
    for lit in literals:
        elements: list[Element] = [(TEXT, vocab(lit.predicate))]
        for arg in lit.args:
            if isinstance(arg, Value):
                values.append(value_vector(arg, problem.scene, lit))
                elements.append((VALUE, len(values) - 1))
                subject = lit.args[0]
                if owned is not None and isinstance(subject, str):
                    owned.setdefault(subject, []).append(len(values) - 1)
            elif arg.startswith("@"):
                elements.append((TEXT, vocab(arg)))
            else:
                elements += part_elements(arg, objects, parents)
        tokens.append(elements)
    return tokens


def _borrowed(problem: Problem, name: str, crops: dict[str, list[np.ndarray]]) -> str | None:
    """The rendered part whose crops stand for an unrendered body (see module doc)."""
    scene = problem.scene
    parts = [r.name for r in scene.regions if r.body == name and r.name != name]
    with contextlib.suppress(KeyError):
        parts += [f"{name}::{d.name}" for d in scene.body(name).doors]
    return next((p for p in parts if p in crops), None)


def featurize(
    problem: Problem,
    crops: dict[str, list[np.ndarray]],
    vocab: Vocabulary,
    key: str = "",
    parents: bool = False,
    door_poses: bool = False,
    plan_values: bool = False,
    shuts: bool = False,
    sizes: bool = False,
    clearances: bool = False,
) -> ProblemFeatures:
    """The object, value and token tables of one problem; `crops` maps name -> per-camera;
    `parents` as in `part_body`, `door_poses` as in `init_literals` (the model's config
    says which it was trained with, as `shuts` and `sizes`); `plan_values` and
    `clearances` as in `ProblemFeatures`."""
    objects: dict[str, int] = {}  # first appearance in goal then init: crop-independent
    values: list[np.ndarray] = []
    goal = _literal_tokens(list(problem.goal), vocab, objects, values, problem, parents)
    literals = init_literals(problem, door_poses, shuts, sizes)
    owned: dict[str, list[int]] = {}
    init = _literal_tokens(literals, vocab, objects, values, problem, parents, owned)
    for name in crops:
        objects.setdefault(name, len(objects))
    names = list(objects)
    shape = next(iter(crops.values()))
    n_cam, (h, w, _) = len(shape), shape[0].shape
    images = np.zeros((len(names), n_cam, h, w, 3), dtype=np.uint8)
    has = np.zeros(len(names), dtype=bool)
    for i, name in enumerate(names):
        source = name if name in crops else _borrowed(problem, name, crops)
        if source is not None:
            images[i] = np.stack(crops[source])
            has[i] = True
    pulls = _pull_values(problem, values) if clearances else {}
    table = np.stack(values) if values else np.zeros((0, CLEARED_VALUE_DIM), np.float32)
    return ProblemFeatures(
        key=key or f"{problem.problem_set}:{problem.seed}",
        objects=names,
        crops=images,
        has_image=has,
        values=table.astype(np.float32),
        goal=goal,
        init=init,
        parents=parents,
        plan_values=plan_values,
        object_values=owned,
        pull_values=pulls,
    )


def _pull_values(
    problem: Problem, values: list[np.ndarray]
) -> dict[tuple[str, frozenset[str]], int]:
    """Each door's clearance for every set of its siblings a plan may have pulled before
    it (`door_arcs.pull_clearance`), appended to `values`; keyed as `pull_values`."""
    out: dict[tuple[str, frozenset[str]], int] = {}
    for body in problem.scene.bodies:
        for door in body.doors:
            names = [d.name for d in siblings(body, door)]
            if len(names) > MAX_SIBLINGS:
                names = []
            for r in range(len(names) + 1):
                for pulled in itertools.combinations(names, r):
                    values.append(clearance_vector(pull_clearance(body, door, pulled)))
                    out[(f"{body.name}::{door.name}", frozenset(pulled))] = len(values) - 1
    return out


def featurize_for(
    config, problem: Problem, crops: dict[str, list[np.ndarray]], vocab: Vocabulary, key: str = ""
) -> ProblemFeatures:
    """`featurize` with the options a model was trained with (its `PigiConfig`: the parts'
    bodies, door poses, plan values, the doors in the way, sizes), as training, validation
    and scoring must all read a problem alike."""
    return featurize(
        problem,
        crops,
        vocab,
        key,
        parents=config.part_parents,
        door_poses=config.door_poses,
        plan_values=config.plan_values,
        shuts=config.shuts,
        sizes=config.sizes,
        clearances=config.clearances,
    )


def plan_tokens(plan: TaskPlan, vocab: Vocabulary, feats: ProblemFeatures) -> list[list[Element]]:
    tokens = []
    pulls = pulls_before(plan.actions) if feats.pull_values else {}
    for step, action in enumerate(plan.actions):
        elements: list[Element] = [(TEXT, vocab(str(action.name)))]
        for arg in action.args:
            if arg not in feats.index:
                raise UnknownName(f"plan action {action} names {arg!r}, not an object here")
            elements.append((OBJECT, feats.index[arg]))
            body = part_body(arg, feats.parents)
            if body in feats.index:
                elements.append((OBJECT, feats.index[body]))
            if feats.plan_values:
                elements += [(VALUE, i) for i in feats.object_values.get(arg, [])]
        if step in pulls:
            elements += _clearance(feats, *pulls[step])
        tokens.append(elements)
    return tokens


def _clearance(feats: ProblemFeatures, door: str, before: frozenset[str]) -> list[Element]:
    """The element of a pull's clearance, given its body's doors the plan pulled before it."""
    index = feats.pull_values.get((door, before), feats.pull_values.get((door, frozenset())))
    return [] if index is None else [(VALUE, index)]
