"""The community: the Mesa model of a foraging colony, its foragers, food, strategies, metrics.

`ColonyModel` (Mesa) is the one place where the terrain, the explorer and Mesa meet; a `Forager`
drives its own navigation `Strategy`; `colony.community.food` places and regrows the food;
`colony.community.metrics` measures trips, coverage and efficiency.
"""

from colony.community.agents import Forager, ForagerState, Sighting
from colony.community.food import FoodPatch, FoodSupply
from colony.community.metrics import Trip
from colony.community.model import ColonyModel, ColonySetupError
from colony.community.strategies import STRATEGIES, Status, Strategy, make_strategy

__all__ = [
    "STRATEGIES",
    "ColonyModel",
    "ColonySetupError",
    "FoodPatch",
    "FoodSupply",
    "Forager",
    "ForagerState",
    "Sighting",
    "Status",
    "Strategy",
    "Trip",
    "make_strategy",
]
