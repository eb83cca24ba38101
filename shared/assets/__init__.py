"""Procedural assets built from primitive shapes: the Fridges' fridges, tables and food,
the Kitchens' row furniture (cabinets, sinks, appliances, counters, pots) and movables
(bottles, medicine, lids), and the unseen-category staplers.

Each asset variant has a stable id (`fridge-03`) so experiments can hold assets out; its
parameters are sampled from ranges with a caller's `numpy.random.Generator`. `ITEMS` maps
every movable's asset id to its `ItemAsset`, whatever its category.
"""

from shared.assets.appliance import DISHWASHERS, OVENS, ApplianceAsset
from shared.assets.bottle import BOTTLES
from shared.assets.cabinet import BASE_CABINETS, TALL_CABINETS, WALL_CABINETS
from shared.assets.carcass import CarcassAsset
from shared.assets.counter import COUNTERS, CounterAsset
from shared.assets.food import FOODS, FoodAsset
from shared.assets.fridge import FRIDGES, FridgeAsset
from shared.assets.items import ItemAsset
from shared.assets.medicine import MEDICINES
from shared.assets.pot import LIDS, POTS, PotAsset
from shared.assets.sink import SINKS, SinkAsset
from shared.assets.stapler import STAPLERS
from shared.assets.table import TABLES, TableAsset

ITEMS: dict[str, ItemAsset] = {**FOODS, **BOTTLES, **MEDICINES, **LIDS, **STAPLERS}
# Every asset with a storage space and shelves (`levels`): fridges and the kitchen cabinets.
CARCASSES: dict[str, CarcassAsset] = {
    **FRIDGES,
    **BASE_CABINETS,
    **WALL_CABINETS,
    **TALL_CABINETS,
}

__all__ = [
    "BASE_CABINETS",
    "BOTTLES",
    "CARCASSES",
    "COUNTERS",
    "DISHWASHERS",
    "FOODS",
    "FRIDGES",
    "ITEMS",
    "LIDS",
    "MEDICINES",
    "OVENS",
    "POTS",
    "SINKS",
    "STAPLERS",
    "TABLES",
    "TALL_CABINETS",
    "WALL_CABINETS",
    "ApplianceAsset",
    "CarcassAsset",
    "CounterAsset",
    "FoodAsset",
    "FridgeAsset",
    "ItemAsset",
    "PotAsset",
    "SinkAsset",
    "TableAsset",
]
