"""Refining a task plan: bind each action's continuous values by sampling, with
backtracking, inside a per-plan budget of time and attempts.

Each action has a sampler that yields candidate bindings (base pose, grasp, IK solution,
approach and OMPL arm motion); a candidate is taken only when every step is
collision-free. When an action runs out of candidates the search backtracks to the
previous action and draws a new candidate there.
"""

from __future__ import annotations

import itertools
import math
import time
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from services.planner.refinement.collision import Attachment, CollisionChecker
from services.planner.refinement.frames import gripper_orientation, offset
from services.planner.refinement.kinematics import ArmIK, grasp_frame, joint_limits
from services.planner.refinement.motion import plan_arm_motion
from services.planner.refinement.opening import shut_opening
from services.planner.refinement.outcome import SHUT, Refinement, Status
from shared.assets import FOODS, FRIDGES
from shared.assets.food import MAX_GRASP_WIDTH
from shared.assets.fridge import WALL
from shared.domain.relations import locate, region_frame
from shared.schemas import Action, ActionName, Pose, Problem, RegionKind, TaskPlan
from shared.schemas.solution import Binding, Segment
from shared.world import World
from shared.world.robot import HAND_HALF_WIDTH, TUCKED_ARM

APPROACH = 0.08  # straight-line approach and retreat, metres
# Into or out of a storage space the straight line is longer: it starts outside the front,
# so the OMPL motion runs in open space rather than threading the fridge's opening.
SPACE_APPROACH = 0.24
APPROACH_STEP = 0.01  # metres between the line's IK waypoints
PULL_STEP = 0.06
BASE_STEP = 0.05
ROOM_X = -0.9  # open floor in front of the furniture, for base detours
SIDE_GRASP_CLEARANCE = 0.03  # grip at least this high on an item
SIDE_GRASP_TILT = (0.0, 0.9)  # rad below horizontal
SIDE_GRASP_SPREAD = 0.6  # rad around +x (from the room side) for items on tables
END_ON_EXTRA = 0.6  # rad further round that an end-on grasp of a long item may come from
IK_BRANCHES = 8  # arm postures tried at one grasp before the grasp is given up
MAX_JOINT_JUMP = 0.6  # rad per pull step: more means IK jumped to another branch
TOP_GRASP_PROBABILITY = 0.25  # side grasps are the ones that fit into fridges
SPACE_GRASP_SPREAD = 0.25  # rad around a storage space's inward axis, for items inside
SPACE_GRASP_TILT = (0.0, 0.35)  # rad below horizontal, under shelves and ceilings
SPACE_REACH_DEPTH = 0.25  # placements inside a space stay this close to its open front
BASE_REACH = (0.35, 0.9)  # base centre to target, horizontally, for inverse reachability
BASE_SIDE = 0.35  # lateral spread of sampled base poses


@dataclass(frozen=True)
class Budget:
    """Per-plan refinement budget, counted in work so outcomes do not depend on machine load:
    sized so that a typical infeasible plan costs a few seconds. `seconds` is a safety cap."""

    seconds: float = 20.0
    # Halved from 60 and 4,000 once the opening check took the hopeless plans: on 20
    # seeds per set the planner then solves every problem in 120 s, where the double budget
    # misses two fridge-to-fridge problems (bench/planning_baseline.py compares both).
    attempts: int = 30  # candidate draws over the whole plan
    samples_per_action: int = 6  # candidate draws before an action gives up (backtracks)
    motion_checks: int = 2000  # validity checks per OMPL query


class OutOfBudget(Exception):
    pass


@dataclass
class _Step:
    binding: Binding
    segments: list[Segment]
    held: Attachment | None


class Refiner:
    def __init__(self, problem: Problem, budget: Budget = Budget(), seed: int = 0) -> None:
        self.problem = problem
        self.budget = budget
        self.seed = seed
        self.world = World(problem.scene)

    def close(self) -> None:
        self.world.close()

    def __enter__(self) -> Refiner:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- the plan-level search --------------------------------------------------------
    def refine(self, plan: TaskPlan) -> Refinement:
        rng = np.random.default_rng([self.seed, *(ord(ch) for ch in plan.skeleton[:64])])
        self.rng = rng
        self.check_rng = np.random.default_rng([self.seed, 1])
        self.ik = ArmIK(self.world, rng)
        self.checker = CollisionChecker(self.world)
        self.lower, self.upper = joint_limits(self.world)
        self.failures: Counter[tuple[int, str]] = Counter()
        self.actions = plan.actions
        self.deadline = time.perf_counter() + self.budget.seconds
        self.attempts = 0
        start = time.perf_counter()
        steps: list[_Step] = []
        status = Status.FAILURE
        with self.world.saved():
            shut = shut_opening(self.world, plan.actions, self._check_placement, SPACE_APPROACH)
            if shut is not None:
                return Refinement(
                    plan=plan,
                    status=Status.FAILURE,
                    seconds=time.perf_counter() - start,
                    attempts=0,
                    failed_action=shut.action,
                    failed_sampler=SHUT,
                    colliding=shut.doors,
                )
            try:
                if self._search(plan.actions, 0, None, steps):
                    status = Status.SUCCESS
            except OutOfBudget:
                status = Status.TIMEOUT
        seconds = time.perf_counter() - start
        if status == Status.SUCCESS:
            return Refinement(
                plan=plan,
                status=status,
                seconds=seconds,
                attempts=self.attempts,
                bindings=[s.binding for s in steps],
                segments=[seg for s in steps for seg in s.segments],
            )
        # Report the deepest action that failed, and the sampler that failed most there.
        deepest = max((a for a, _ in self.failures), default=0)
        at_deepest = [(n, s) for (a, s), n in self.failures.items() if a == deepest]
        sampler = max(at_deepest)[1] if at_deepest else "none"
        colliding = [name for name, _ in Counter(self.checker.seen).most_common(3)]
        return Refinement(
            plan=plan,
            status=status,
            seconds=seconds,
            attempts=self.attempts,
            failed_action=deepest,
            failed_sampler=sampler,
            colliding=colliding,
        )

    def _search(self, actions, index: int, held: Attachment | None, steps: list[_Step]) -> bool:
        if index == len(actions):
            return True
        for _ in range(self.budget.samples_per_action):
            self._tick()
            with self.world.saved():
                step = self._sample(actions[index], index, held)
                if step is None:
                    continue
                self._apply(step, actions[index])
                steps.append(step)
                if self._search(actions, index + 1, step.held, steps):
                    return True
                steps.pop()
        return False

    def _tick(self) -> None:
        self.attempts += 1
        if time.perf_counter() > self.deadline or self.attempts > self.budget.attempts:
            raise OutOfBudget

    def _fail(self, index: int, sampler: str) -> None:
        self.failures[(index, sampler)] += 1

    def _apply(self, step: _Step, action: Action) -> None:
        """Leave the world as the action leaves it (held items move with the hand later)."""
        b = step.binding
        if action.name == ActionName.PLACE and b.pose is not None:
            x, y, z, yaw = b.pose
            self.world.set_pose(action.args[0], Pose(x=x, y=y, z=z, yaw=yaw))
        if action.name == ActionName.PULL and b.door_angle is not None:
            self.world.set_door(action.args[0], b.door_angle)
        self.world.robot.set_base(*b.base)
        self.world.robot.set_arm(TUCKED_ARM)
        if step.held is not None:
            self.checker.place_attached(step.held)

    def _sample(self, action: Action, index: int, held: Attachment | None) -> _Step | None:
        """One candidate binding for `action`; the world is left as it was found."""
        with self.world.saved():
            return self._sample_in_place(action, index, held)

    def _sample_in_place(self, action: Action, index: int, held: Attachment | None):
        match action.name:
            case ActionName.PICK:
                return self._pick(action, index)
            case ActionName.PLACE:
                return self._place(action, index, held)
            case ActionName.PULL:
                return self._pull(action, index)
        return None

    # --- shared pieces ----------------------------------------------------------------
    def _base_for(self, target, approach: np.ndarray, index: int, held) -> tuple | None:
        """Inverse reachability: a collision-free base pose behind the approach direction."""
        d = np.array([approach[0], approach[1]])
        if np.linalg.norm(d) < 1e-6:
            d = np.array([1.0, 0.0])
        d /= np.linalg.norm(d)
        for _ in range(8):
            r = self.rng.uniform(*BASE_REACH)
            side = self.rng.uniform(-BASE_SIDE, BASE_SIDE)
            xy = np.array(target[:2]) - r * d + side * np.array([-d[1], d[0]])
            yaw = math.atan2(d[1], d[0]) + self.rng.uniform(-0.35, 0.35)
            base = (float(xy[0]), float(xy[1]), float(yaw))
            self.world.robot.set_base(*base)
            self.world.robot.set_arm(TUCKED_ARM)
            if self.checker.free(held):
                return base
        self._fail(index, "base pose")
        return None

    def _base_path(self, start, goal, held, index: int) -> list | None:
        """A collision-free base path with the arm tucked: straight if that is free; else
        turn on the spot at one end; else back out into the room (-x), across, and in
        again (turning out in the open)."""
        safe_x = min(start[0], goal[0], ROOM_X)
        routes = (
            [start, goal],
            [start, (start[0], start[1], goal[2]), goal],  # turn first, then drive
            [start, (goal[0], goal[1], start[2]), goal],  # drive, then turn
            [start, (safe_x, start[1], start[2]), (safe_x, goal[1], goal[2]), goal],
            [start, (safe_x, start[1], 0.0), (safe_x, goal[1], 0.0), goal],
        )
        for corners in routes:
            path = self._base_polyline(corners, held)
            if path is not None:
                return path
        self._fail(index, "base motion")
        return None

    def _base_polyline(self, corners, held) -> list | None:
        path = [corners[0]]
        for a, b in itertools.pairwise(corners):
            steps = max(1, math.ceil(math.dist(a[:2], b[:2]) / BASE_STEP))
            turn = math.remainder(b[2] - a[2], 2 * math.pi)
            for t in range(1, steps + 1):
                s = t / steps
                base = (a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), a[2] + s * turn)
                self.world.robot.set_base(*base)
                self.world.robot.set_arm(TUCKED_ARM)
                if not self.checker.free(held):
                    return None
                path.append(base)
        return path

    def _valid_fn(self, held, allowed=frozenset()):
        """Validity of arm configurations at the current base pose (checked already)."""

        def valid(q) -> bool:
            self.world.robot.set_arm(q)
            return self.checker.free(held, allowed, base_moved=False)

        return valid

    def _reach(self, base, grasp_pos, quat, approach, index, held, allowed, distance=APPROACH):
        """IK at the grasp and pre-grasp (`distance` back along the approach), a
        collision-free straight approach, and an OMPL motion from the tucked arm to the
        pre-grasp. Returns (motion, approach) paths."""
        self.world.robot.set_base(*base)
        valid_near = self._valid_fn(held, allowed)
        found = self._approach_line(grasp_pos, quat, approach, valid_near, index, distance)
        if found is None:
            return None
        q_pre, line = found
        motion = plan_arm_motion(
            TUCKED_ARM,
            q_pre,
            self.lower,
            self.upper,
            self._valid_fn(held),
            self.budget.motion_checks,
        )
        if motion is None:
            self._fail(index, "arm motion")
            return None
        return motion, line

    def _approach_line(self, grasp_pos, quat, approach, valid_near, index, distance):
        """The pre-grasp and a collision-free straight line from it to the grasp, trying up
        to IK_BRANCHES arm postures at the grasp; None (and the failing step counted) if
        none works."""
        reason = "inverse kinematics"
        for q_grasp in itertools.islice(self.ik.solutions(grasp_pos, quat), IK_BRANCHES):
            if not valid_near(q_grasp):
                reason = "approach"
                continue
            pre = offset(grasp_pos, approach, -distance)
            q_pre = self.ik.solve(pre, quat, seed=q_grasp, restart=False)  # same branch
            if q_pre is None:
                continue
            line = self._cartesian_line(grasp_pos, quat, approach, q_pre, distance)
            reason = "approach"
            if line is not None and all(valid_near(q) for q in line):
                return q_pre, line
        self._fail(index, reason)
        return None

    def _cartesian_line(self, grasp_pos, quat, approach, q_pre, distance) -> list | None:
        """Joint waypoints moving the hand in a straight line from the pre-grasp to the grasp,
        each solved by IK from the one before (so the path stays on one IK branch)."""
        line = [q_pre]
        steps = max(1, round(distance / APPROACH_STEP))
        for t in range(1, steps + 1):
            target = offset(grasp_pos, approach, -distance * (1 - t / steps))
            q = self.ik.solve(target, quat, seed=line[-1], restart=False)
            if q is None or max(abs(np.asarray(q) - line[-1])) > MAX_JOINT_JUMP:
                return None
            line.append(q)
        return line

    def _retreat(self, line, held, index, touching: frozenset[str] = frozenset()):
        """Back out along the approach line, then an OMPL motion to the tucked arm."""
        back = list(reversed(line))
        near = self._valid_fn(held, touching)
        if not all(near(q) for q in back):
            self._fail(index, "retreat")
            return None
        valid = self._valid_fn(held)
        motion = plan_arm_motion(
            back[-1],
            TUCKED_ARM,
            self.lower,
            self.upper,
            valid,
            self.budget.motion_checks,
        )
        if motion is None:
            self._fail(index, "arm motion")
        return motion

    # --- pick ---------------------------------------------------------------------------
    def _grasps(
        self, body: str, index: int, into_space: bool = False
    ) -> Iterator[tuple[str, np.ndarray, np.ndarray, float]]:
        """Candidate grasps: (name, approach direction, finger opening axis, height).

        Top grasps come straight down; side grasps come from the robot's side, level or
        tilted down (a level hand low over a table puts the wrist into it; a tilted one
        still reaches in under a shelf). Inside a storage space the hand can only come in
        through the open front, nearly level: side grasps only, close to the inward axis.
        An item that the plan places into a space next is held the same way (the grasp is
        kept through the place), so its grasps are nearly level side grasps too."""
        food = self.problem.scene.body(body)
        asset, params = FOODS[food.asset.id], food.asset.params
        height = asset.height(params)
        pose = self.world.pose(body)
        region = locate(self.problem.scene, body, pose)
        inside = region is not None and region.kind == RegionKind.SPACE
        heading = self._inward_heading(region.name) if inside else 0.0
        spread = SPACE_GRASP_SPREAD if inside else SIDE_GRASP_SPREAD
        tilts = SPACE_GRASP_TILT if inside or into_space else SIDE_GRASP_TILT
        top = 0.0 if inside or into_space else TOP_GRASP_PROBABILITY

        def fits(opening_yaw: float) -> bool:
            return asset.width_across(params, opening_yaw - pose.yaw) <= MAX_GRASP_WIDTH

        for _ in range(4):
            if self.rng.random() < top:
                # Fingers close across the item's narrow side (any side of a round item).
                yaw = pose.yaw + math.pi / 2 + self.rng.uniform(-0.15, 0.15)
                yaw += math.pi * int(self.rng.integers(2))
                if not fits(yaw):
                    yaw = self.rng.uniform(-math.pi, math.pi)
                yield (
                    f"top-{yaw:.2f}",
                    np.array([0.0, 0.0, -1.0]),
                    np.array([math.cos(yaw), math.sin(yaw), 0.0]),
                    max(height - 0.025, height / 2),
                )
            else:
                theta = heading + self.rng.uniform(-spread, spread)
                if not fits(theta + math.pi / 2):
                    # A long item is taken end-on: come in along its long axis, from the end
                    # nearer the usual heading, when that is not too far round.
                    def off(t: float) -> float:
                        return abs(math.remainder(t - heading, 2 * math.pi))

                    ends = (pose.yaw + k * math.pi + self.rng.uniform(-0.1, 0.1) for k in (0, 1))
                    theta = min(ends, key=off)
                    if off(theta) > spread + END_ON_EXTRA:
                        self._fail(index, "grasp width")
                        continue
                tilt = self.rng.uniform(*tilts)
                d = np.array(
                    [
                        math.cos(theta) * math.cos(tilt),
                        math.sin(theta) * math.cos(tilt),
                        -math.sin(tilt),
                    ]
                )
                grip = max(self.rng.uniform(0.5, 1.0) * height - 0.01, SIDE_GRASP_CLEARANCE)
                yield (
                    f"side-{theta:.2f}-tilt-{tilt:.2f}",
                    d,
                    np.array([-math.sin(theta), math.cos(theta), 0.0]),
                    grip,
                )

    def _placed_into_space(self, obj: str, index: int) -> bool:
        """Whether the plan's next place of `obj` after action `index` is into a space."""
        for later in self.actions[index + 1 :]:
            if later.name == ActionName.PLACE and later.args[0] == obj:
                return self.problem.scene.region(later.args[1]).kind == RegionKind.SPACE
        return False

    def _pick(self, action: Action, index: int) -> _Step | None:
        (obj,) = action.args
        pose = self.world.pose(obj)
        start_base = self.world.robot.base()
        region = locate(self.problem.scene, obj, pose)
        distance = SPACE_APPROACH if region and region.kind == RegionKind.SPACE else APPROACH
        for name, approach, opening, h in self._grasps(
            obj, index, self._placed_into_space(obj, index)
        ):
            self.world.set_pose(obj, pose)  # a failed candidate may have carried it off
            grasp_pos = (pose.x, pose.y, pose.z + h)
            quat = gripper_orientation(approach, opening)
            base = self._base_for(grasp_pos, approach, index, None)
            if base is None:
                continue
            # The open fingers come around the item without touching it (the validator's
            # rule too): contact is allowed only once it is held.
            reached = self._reach(
                base, grasp_pos, quat, approach, index, None, frozenset(), distance
            )
            if reached is None:
                continue
            motion, line = reached
            c = self.world.client
            self.world.robot.set_arm(line[-1])
            hand_pos, hand_quat = grasp_frame(self.world)
            body_pos, body_quat = c.getBasePositionAndOrientation(self.world.body_ids[obj])
            inv = c.invertTransform(hand_pos, hand_quat)
            held = Attachment(obj, c.multiplyTransforms(*inv, body_pos, body_quat))
            lift = self._retreat(line, held, index)
            if lift is None:
                continue
            # The base drives up before the grasp: the item stands where it was, not where
            # the last checked arm configuration carried it.
            self.world.set_pose(obj, pose)
            base_path = self._base_path(start_base, base, None, index)
            if base_path is None:
                continue
            segments = [
                Segment(kind="base", action=index, base=base_path, arm=[TUCKED_ARM]),
                Segment(kind="arm", action=index, base=[base], arm=motion),
                Segment(kind="approach", action=index, base=[base], arm=line),
                Segment(
                    kind="retreat", action=index, base=[base], arm=list(reversed(line)), held=obj
                ),
                Segment(kind="arm", action=index, base=[base], arm=lift, held=obj),
            ]
            binding = Binding(action=index, text=str(action), base=base, grasp=name)
            return _Step(binding, segments, held)
        self._fail(index, "grasp")
        return None

    # --- place --------------------------------------------------------------------------
    def _check_placement(self, obj: str, region_name: str):
        """Placements for the opening check, from their own generator (the search's draws
        stay as they were)."""
        return self._placement(obj, region_name, self.check_rng)

    def _placement(
        self, obj: str, region_name: str, rng: np.random.Generator | None = None
    ) -> tuple[float, float, float, float] | None:
        rng = self.rng if rng is None else rng
        scene = self.problem.scene
        region = scene.region(region_name)
        food = scene.body(obj)
        radius = FOODS[food.asset.id].footprint_radius(food.asset.params) + 0.01
        height = FOODS[food.asset.id].height(food.asset.params)
        frame = region_frame(scene, region)
        hx, hy, _hz = region.half_extents
        if region.kind == RegionKind.SURFACE:
            levels = [0.0]
        else:
            body = scene.body(region.body)
            asset = FRIDGES[body.asset.id]
            levels = [
                z - region.box_pose.z
                for z, free in asset.levels(body.asset.params)
                if free > height + 0.02
            ]
            hx -= WALL / 2
        # Inside a space, keep room for the hand between the item and the side walls.
        side = max(radius, HAND_HALF_WIDTH) if region.kind == RegionKind.SPACE else radius
        if not levels or hx <= radius or hy <= side:
            return None
        # ... and within reach of its open front (the frame's +x end).
        back = (
            max(-hx + radius, hx - SPACE_REACH_DEPTH)
            if region.kind == RegionKind.SPACE
            else -hx + radius
        )
        local = Pose(
            x=float(rng.uniform(back, hx - radius)),
            y=float(rng.uniform(-hy + side, hy - side)),
            z=float(levels[int(rng.integers(len(levels)))]) + 0.002,
        )
        world = frame.compose(local)
        return (world.x, world.y, world.z, 0.0)

    def _inward_heading(self, region_name: str) -> float:
        """Direction to reach into a region: through a fridge's open front, or across a
        table from the room side (-x)."""
        scene = self.problem.scene
        region = scene.region(region_name)
        if region.kind == RegionKind.SPACE:
            return scene.body(region.body).pose.yaw + math.pi
        return 0.0

    def _place(self, action: Action, index: int, held: Attachment | None) -> _Step | None:
        obj, region = action.args
        if held is None or held.body != obj:
            self._fail(index, "holding")
            return None
        c = self.world.client
        start_base = self.world.robot.base()
        into = self.problem.scene.region(region).kind == RegionKind.SPACE
        distance = SPACE_APPROACH if into else APPROACH
        for _ in range(4):
            spot = self._placement(obj, region)
            if spot is None:
                self._fail(index, "placement")
                return None
            x, y, z, _ = spot
            # Keep the grasp: the item's new pose fixes where the hand must be. Turn the
            # item so that a side grasp reaches in from the open side of the region.
            inv = c.invertTransform(*held.grasp_to_body)
            _, hand0 = c.multiplyTransforms((0, 0, 0), (0, 0, 0, 1), *inv)
            approach0 = np.array(c.getMatrixFromQuaternion(hand0)).reshape(3, 3)[:, 2]
            if abs(approach0[2]) > 0.7:
                yaw = float(self.rng.uniform(-math.pi, math.pi))
            else:
                spread = SPACE_GRASP_SPREAD if into else 0.5
                heading = self._inward_heading(region) + float(self.rng.uniform(-spread, spread))
                yaw = heading - math.atan2(approach0[1], approach0[0])
            body_quat = c.getQuaternionFromEuler((0, 0, yaw))
            hand_pos, hand_quat = c.multiplyTransforms((x, y, z), body_quat, *inv)
            approach = np.array(c.getMatrixFromQuaternion(hand_quat)).reshape(3, 3)[:, 2]
            with self.world.saved():
                self.world.robot.set_base(100, 100, 0)
                self.world.set_pose(
                    obj, Pose(x=x, y=y, z=z, yaw=c.getEulerFromQuaternion(body_quat)[2])
                )
                blocked = [
                    a for pair in self.world.collisions() for a in pair if obj in pair and a != obj
                ]
            if blocked:
                self.checker.seen.update({b: 1 for b in blocked})
                self._fail(index, "placement")
                continue
            base = self._base_for(hand_pos, approach, index, held)
            if base is None:
                continue
            reached = self._reach(
                base, hand_pos, hand_quat, approach, index, held, frozenset(), distance
            )
            if reached is None:
                continue
            motion, line = reached
            self.world.robot.set_arm(line[-1])
            self.checker.place_attached(held)
            placed = self.world.pose(obj)
            retreat = self._retreat(line, None, index, touching=frozenset({obj}))
            if retreat is None:
                continue
            base_path = self._base_path(start_base, base, held, index)
            if base_path is None:
                continue
            segments = [
                Segment(kind="base", action=index, base=base_path, arm=[TUCKED_ARM], held=obj),
                Segment(kind="arm", action=index, base=[base], arm=motion, held=obj),
                Segment(kind="approach", action=index, base=[base], arm=line, held=obj),
                Segment(kind="retreat", action=index, base=[base], arm=list(reversed(line))),
                Segment(kind="arm", action=index, base=[base], arm=retreat),
            ]
            binding = Binding(action=index, text=str(action), base=base, pose=placed.as_tuple())
            return _Step(binding, segments, None)
        return None

    # --- pull ---------------------------------------------------------------------------
    def _handle(self, door: str, angle: float):
        """World grasp pose of a door's handle at `angle`: approach into the door face."""
        body_name, _, link = door.partition("::")
        body = self.problem.scene.body(body_name)
        spec = next(ln for ln in body.links if ln.name == link)
        handle = spec.shapes[1].pose  # the bar, in the door's hinge frame
        self.world.set_door(door, angle)
        c = self.world.client
        state = c.getLinkState(
            self.world.body_ids[body_name], self.world.link_indices[(body_name, link)]
        )
        frame_pos, frame_quat = state[4], state[5]
        pos, _ = c.multiplyTransforms(frame_pos, frame_quat, handle.position, (0, 0, 0, 1))
        rot = np.array(c.getMatrixFromQuaternion(frame_quat)).reshape(3, 3)
        approach = -rot[:, 0]  # into the door
        return pos, gripper_orientation(approach, rot[:, 1]), approach

    def _pull(self, action: Action, index: int) -> _Step | None:
        """Grasp the handle, then open the door to a sampled angle with the arm held still
        and the holonomic base following the handle's arc (as a person walks a door open)."""
        (door,) = action.args
        body_name, _, link = door.partition("::")
        spec = next(ln for ln in self.problem.scene.body(body_name).links if ln.name == link)
        a0 = self.world.door_angle(door)
        lo = min(spec.joint.upper, max(a0 + 0.5, 1.2))
        if lo <= a0 + 0.1:
            self._fail(index, "door angle")
            return None
        a1 = float(self.rng.uniform(lo, spec.joint.upper))
        pos, quat, approach = self._handle(door, a0)
        start_base = self.world.robot.base()
        base = self._base_for(pos, approach, index, None)
        if base is None:
            return None
        allowed = frozenset({door})
        reached = self._reach(base, pos, quat, approach, index, None, allowed)
        if reached is None:
            return None
        motion, line = reached
        q_hold = line[-1]
        heading0 = math.atan2(approach[1], approach[0])
        offset0 = np.array(base[:2]) - np.array(pos[:2])
        arc_base, arc_angles = [base], [a0]
        steps = max(1, math.ceil((a1 - a0) / PULL_STEP))
        for t in range(1, steps + 1):
            angle = a0 + (a1 - a0) * t / steps
            p, _, d = self._handle(door, angle)
            turn = math.atan2(d[1], d[0]) - heading0
            c, s_ = math.cos(turn), math.sin(turn)
            xy = np.array(p[:2]) + np.array(
                [c * offset0[0] - s_ * offset0[1], s_ * offset0[0] + c * offset0[1]]
            )
            b = (float(xy[0]), float(xy[1]), float(math.remainder(base[2] + turn, 2 * math.pi)))
            self.world.robot.set_base(*b)
            self.world.robot.set_arm(q_hold)
            if not self.checker.free(None, allowed) or self._door_blocked(door):
                self._fail(index, "pull arc")
                return None
            arc_base.append(b)
            arc_angles.append(angle)
        end = arc_base[-1]
        _, _, end_approach = self._handle(door, a1)
        back = [
            (
                end[0] - end_approach[0] * APPROACH * t / 4,
                end[1] - end_approach[1] * APPROACH * t / 4,
                end[2],
            )
            for t in range(5)
        ]
        for b in back:
            self.world.robot.set_base(*b)
            if not self.checker.free(None, allowed):
                self._fail(index, "pull retreat")
                return None
        retreat = plan_arm_motion(
            q_hold,
            TUCKED_ARM,
            self.lower,
            self.upper,
            self._valid_fn(None),
            self.budget.motion_checks,
        )
        if retreat is None:
            self._fail(index, "arm motion")
            return None
        self.world.set_door(door, a0)
        base_path = self._base_path(start_base, base, None, index)
        if base_path is None:
            return None
        segments = [
            Segment(kind="base", action=index, base=base_path, arm=[TUCKED_ARM]),
            Segment(kind="arm", action=index, base=[base], arm=motion),
            Segment(kind="approach", action=index, base=[base], arm=line),
            Segment(
                kind="pull",
                action=index,
                base=arc_base,
                arm=[q_hold],
                door=door,
                door_angles=arc_angles,
                grasped_handle=door,
            ),
            Segment(kind="retreat", action=index, base=back, arm=[q_hold], grasped_handle=door),
            Segment(kind="arm", action=index, base=[back[-1]], arm=retreat),
        ]
        binding = Binding(action=index, text=str(action), base=back[-1], door_angle=a1)
        return _Step(binding, segments, None)

    def _door_blocked(self, door: str) -> bool:
        body_name, _, link = door.partition("::")
        c = self.world.client
        fid, li = self.world.body_ids[body_name], self.world.link_indices[(body_name, link)]
        for point in c.getContactPoints(bodyA=fid, linkIndexA=li):
            if point[8] < -1e-3 and point[2] not in self.world.robot.body_ids:
                self.checker.seen[self.world.part(point[2], point[4]).name] = 1
                return True
        return False
