"""Building a Scene in PyBullet."""

from shared.world.world import Part, World, WorldState

__all__ = ["Part", "World", "WorldState"]
