"""Building a Scene in PyBullet."""

from shared.world.world import NoRobot, Part, World, WorldState

__all__ = ["NoRobot", "Part", "World", "WorldState"]
