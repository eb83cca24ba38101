"""What every problem generator does the same way: naming items, rounding poses, and
writing the sampled state (door angles, item poses, the robot's base) into the scene."""

from __future__ import annotations

from collections import Counter

from shared.schemas import Pose, RobotConfig, Scene


def item_names(stems: list[str]) -> list[str]:
    """`tomato1`, `tomato2`, `apple1`: each stem numbered in order of appearance."""
    counts: Counter[str] = Counter()
    names = []
    for stem in stems:
        counts[stem] += 1
        names.append(f"{stem}{counts[stem]}")
    return names


def label_stem(label: str) -> str:
    """An item's name stem from its asset label: its last word (`milk carton` -> `carton`)."""
    return label.split()[-1]


def rounded(pose: Pose) -> Pose:
    return Pose(x=round(pose.x, 4), y=round(pose.y, 4), z=round(pose.z, 4), yaw=round(pose.yaw, 4))


def with_state(
    scene: Scene, angles: dict[str, float], poses: dict[str, Pose], base: tuple[float, float, float]
) -> Scene:
    """The scene with these door angles (`body::door`), body poses and robot base."""
    bodies = []
    for body in scene.bodies:
        update: dict = {}
        if body.name in poses:
            update["pose"] = poses[body.name]
        if body.links:
            update["links"] = [
                link.model_copy(
                    update={
                        "joint": link.joint.model_copy(
                            update={
                                "position": angles.get(
                                    f"{body.name}::{link.name}", link.joint.position
                                )
                            }
                        )
                    }
                )
                for link in body.links
            ]
        bodies.append(body.model_copy(update=update))
    data = scene.model_dump()
    data["bodies"] = [b.model_dump() for b in bodies]
    data["robot"] = RobotConfig(base=base, arm=list(scene.robot.arm)).model_dump()
    return Scene.model_validate(data)
