"""Procedural assets: fridges, tables and food built from primitive shapes.

Each asset variant has a stable id (`fridge-03`) so experiments can hold assets out; its
parameters are sampled from ranges with a caller's `numpy.random.Generator`.
"""

from shared.assets.food import FOODS, FoodAsset
from shared.assets.fridge import FRIDGES, FridgeAsset
from shared.assets.table import TABLES, TableAsset

__all__ = ["FOODS", "FRIDGES", "TABLES", "FoodAsset", "FridgeAsset", "TableAsset"]
