"""The forager: a Mesa agent that drives its own navigator (strategy) to find and fetch food.

A `Forager` holds a `Strategy` object (its navigator, with its own memory or planner), the
patches it has seen with their last-seen quantity, what it carries, and its open trip. Each step:

1. decide, if it is at the nest ready to leave (after a deposit, or at the start): go to the
   known patch whose last-seen quantity is above zero that is nearest by the shortest known path
   (`Strategy.known_lengths`: through the forager's memory, its link graph, as the way home;
   patches with no known path come after those with one, by straight-line distance; ties by
   straight-line distance, then id; a strategy that keeps no memory ranks them all by
   straight-line distance), else explore. The patch is walked to by that known path when there is
   one, optimistically through the unknown otherwise (`Strategy.go_by_known`); which of the two,
   the trip records (``out_route``: ``known`` or ``optimistic``, for the last leg to the patch);
2. move one step (`Strategy.step`);
3. look: every patch within the view radius on a free sight line is (re)recorded with its
   quantity now;
4. act on where it is:

   - ``explore``: a non-empty patch in its records -> ``go_to_food``; the strategy has explored
     everything -> ``go_home`` (and ``idle`` at the nest);
   - ``go_to_food``: on the patch -> take ``min(capacity, quantity)``; with food -> ``carry_home``
     (the trip's pickup: the strategy's known-optimal return length and the true one are
     recorded); an empty patch, or a goal the strategy declares unreachable -> the next known
     patch, or ``explore``; a target seen empty on the way -> the same;
   - ``carry_home`` / ``go_home``: at the nest -> ``deposit`` (the food is delivered, the trip is
     complete) or ``idle``.

``deposit`` lasts the step of arrival; sharing at the nest (`share_at_nest`) happens at the end of
that step; the forager leaves in the next one.

Sharing, among the foragers at the nest at the end of a step (the model decides who is: within
its ``nest_radius`` of the nest):
``"none"``; ``"patches"``: each learns the others' patch records (the most recent sighting of
each patch wins); ``"maps"``: also the memories are merged, so each ends with the union
(`TerrainMemory.merge`, commutative and idempotent; strategies without a memory do not take part).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING, Any

import mesa
import numpy as np

from colony.community.metrics import Trip
from colony.community.strategies import Status, Strategy

if TYPE_CHECKING:
    from colony.community.model import ColonyModel

__all__ = ["Forager", "ForagerState", "Sighting", "share_at_nest"]


class ForagerState(Enum):
    """What a forager is doing."""

    EXPLORE = "explore"
    GO_TO_FOOD = "go_to_food"
    CARRY_HOME = "carry_home"
    DEPOSIT = "deposit"
    GO_HOME = "go_home"
    IDLE = "idle"


_STATE_NAMES = {s: s.value for s in ForagerState}
# Module constants: the hot path reads these instead of looking the members up on the class.
_EXPLORE = ForagerState.EXPLORE
_GO_TO_FOOD = ForagerState.GO_TO_FOOD
_CARRY_HOME = ForagerState.CARRY_HOME
_DEPOSIT = ForagerState.DEPOSIT
_GO_HOME = ForagerState.GO_HOME
_IDLE = ForagerState.IDLE
_REACHED = Status.REACHED
_UNREACHABLE = Status.UNREACHABLE
_EXPLORED = Status.EXPLORED


@dataclass(frozen=True)
class Sighting:
    """What a forager knows of one patch: its quantity when last seen, and when."""

    quantity: int
    step: int


class Forager(mesa.Agent):
    """A forager of the colony.

    Args:
        model: The `ColonyModel`.
        navigator: Its own strategy object (at the nest).
        nest: The nest.
        capacity: Units it can carry per trip.

    Attributes:
        navigator: Its `Strategy`.
        state: Its `ForagerState`.
        carrying: Units carried now.
        food_delivered: Units delivered so far.
        known: Patch id -> `Sighting`.
        unreachable: Patches its strategy gave up on (forgotten once seen again).
        target: The patch it is heading for, or None.
        trips: Its completed trips.
    """

    def __init__(self, model: ColonyModel, navigator: Strategy, nest: Any, capacity: int = 1):
        super().__init__(model)
        self.navigator = navigator
        self.nest = (float(nest[0]), float(nest[1]))
        self.capacity = int(capacity)
        self.carrying = 0
        self.food_delivered = 0
        self.known: dict[int, Sighting] = {}
        self.unreachable: set[int] = set()
        self.target: int | None = None
        self.trips: list[Trip] = []
        self.state = ForagerState.DEPOSIT  # at the nest, ready to leave
        self._depart: tuple[int, float] | None = None
        self._pickup: tuple[int, int, float, float, float, int, str] | None = None
        self._route_kind = "optimistic"  # how the leg to the target was set (`_choose_food`)
        self._trip_patch = -1
        self._true_return = math.nan
        # The `known` dict in which `_choose_food` last found nothing to go for (None: since
        # changed). Exploring foragers ask every step; the answer can change only when `known`
        # changes (a sighting, a pickup, or a new dict from sharing) or a patch leaves
        # `unreachable` (on a sighting), so until then the scan is skipped.
        self._nothing_in: dict[int, Sighting] | None = None
        # A strategy may offer its position as a tuple (``xy``): cheaper than a fresh array.
        self._has_xy = hasattr(navigator, "xy")
        self._xy = self._where()
        self._look()
        self._leave_nest()

    # ------------------------------------------------------------------ reporters

    @property
    def position(self) -> np.ndarray:
        """``(2,)`` where it is."""
        return self.navigator.position

    @property
    def xy(self) -> tuple[float, float]:
        """Where it is, as plain floats (kept after each move: reporters read it every step)."""
        return self._xy

    def _where(self) -> tuple[float, float]:
        p = self.navigator.xy if self._has_xy else self.navigator.position
        return (float(p[0]), float(p[1]))

    @property
    def x(self) -> float:
        """Its x."""
        return self._xy[0]

    @property
    def y(self) -> float:
        """Its y."""
        return self._xy[1]

    @property
    def distance_walked(self) -> float:
        """Distance walked so far."""
        return float(self.navigator.distance_walked)

    @property
    def state_name(self) -> str:
        """Its state as a string."""
        return _STATE_NAMES[self.state]  # Enum.value is a slow descriptor; read every step

    @property
    def at_nest(self) -> bool:
        """Whether it stands exactly on the nest."""
        return self._xy == self.nest

    # ------------------------------------------------------------------ one step

    def step(self) -> None:
        """Decide (at the nest), move, look, act."""
        state = self.state
        if state is _DEPOSIT:
            self._leave_nest()
        elif state is _IDLE:
            if self.carrying or self._xy != self.nest or self._choose_food() is None:
                return
        leaving = self._depart is None and self._xy == self.nest
        before = self.distance_walked if leaving else 0.0  # only a departure needs it
        self.navigator.step()
        self._xy = self._where()
        if leaving and self._xy != self.nest:
            self._depart = (self.model.steps, before)
        self._look()
        self._act()

    def _look(self) -> None:
        model = self.model
        food = model.food
        seen = food.visible_from(model.terrain, self._xy, model.view_radius)
        if seen:
            self._nothing_in = None
            step = model.steps
            for i in seen:
                self.known[i] = Sighting(food[i].quantity, step)
                self.unreachable.discard(i)

    @property
    def view_radius(self) -> float:
        """The view radius of the colony."""
        return float(self.model.view_radius)

    def _act(self) -> None:
        status = self.navigator.status
        state = self.state
        if state is _EXPLORE:
            if self._nothing_in is self.known:  # `_choose_food` would find nothing again
                if status is _EXPLORED:
                    self._go_home()
            elif self._choose_food() is None and status is _EXPLORED:
                self._go_home()
        elif state is _GO_TO_FOOD:
            assert self.target is not None
            if status is _REACHED:
                self._pick_up()
            elif status is _UNREACHABLE:
                self.unreachable.add(self.target)
                self._retarget()
            elif self.known[self.target].quantity <= 0:
                self._retarget()
        elif state is _CARRY_HOME or state is _GO_HOME:
            if status is _REACHED and self._xy == self.nest:
                self._arrive()
            elif status is _UNREACHABLE:  # cannot happen on a connected terrain
                self.state = _IDLE

    # ------------------------------------------------------------------ decisions

    def _choose_food(self) -> int | None:
        """Head for the known non-empty patch nearest by known path; returns its id, or None.

        See the module docstring (step 1): ranked by the shortest known path, walked by it when
        there is one.
        """
        unreachable = self.unreachable
        wanted = [i for i, s in self.known.items() if s.quantity > 0 and i not in unreachable]
        if not wanted:  # the usual case while exploring: nothing to sort, nothing to try
            self._nothing_in = self.known
            return None
        food = self.model.food
        p = self._xy  # the navigator's position (it has not moved since `_xy` was taken)
        where = [food[i].position for i in wanted]
        known = self.navigator.known_lengths(where)
        if known is None:
            known = [math.inf] * len(wanted)
        # inf sorts after every known length: patches with no known path by straight distance.
        options = sorted(
            (k, math.dist(q, p), i) for k, q, i in zip(known, where, wanted, strict=True)
        )
        for _, _, i in options:
            length = self.navigator.go_by_known(food[i].position)
            if self.navigator.status is Status.UNREACHABLE:
                self.unreachable.add(i)
                continue
            self._route_kind = "known" if math.isfinite(length) else "optimistic"
            self.target = i
            self.state = ForagerState.GO_TO_FOOD
            if self.navigator.status is Status.REACHED:
                self._pick_up()
            return i
        if options and self.state is ForagerState.EXPLORE:
            self.navigator.explore()  # the failed attempts replaced its goal: explore on
        return None

    def _retarget(self) -> None:
        self.target = None
        if self._choose_food() is None:
            self._explore()

    def _explore(self) -> None:
        self.target = None
        self.state = ForagerState.EXPLORE
        self.navigator.explore()

    def _leave_nest(self) -> None:
        self._depart = None
        if self._choose_food() is None:
            self._explore()

    def _pick_up(self) -> None:
        assert self.target is not None
        patch = self.model.food[self.target]
        got = patch.take(self.capacity)
        self.known[self.target] = Sighting(patch.quantity, self.model.steps)
        self._nothing_in = None
        if got == 0:
            self._retarget()
            return
        self.carrying = got
        pos = self._xy
        out = self.distance_walked - (self._depart[1] if self._depart else 0.0)
        depart_step = self._depart[0] if self._depart else self.model.steps
        known = float(self.navigator.return_home(self.nest))
        true = self.model.true_return(pos)
        self._pickup = (
            depart_step,
            self.model.steps,
            out,
            self.distance_walked,
            known,
            got,
            self._route_kind,
        )
        self._true_return = true
        self.state = ForagerState.CARRY_HOME
        self._trip_patch = self.target
        self.target = None

    def _go_home(self) -> None:
        self.target = None
        self.navigator.return_home(self.nest)
        self.state = ForagerState.GO_HOME
        if self.at_nest:
            self.state = ForagerState.IDLE

    def _arrive(self) -> None:
        if self.state is ForagerState.GO_HOME:
            self.state = ForagerState.IDLE
            return
        assert self._pickup is not None
        depart_step, pickup_step, out, at_pickup, known, got, route = self._pickup
        self.food_delivered += self.carrying
        self.model.food_delivered += self.carrying
        trip = Trip(
            agent_id=int(self.unique_id),
            patch_id=int(self._trip_patch),
            depart_step=int(depart_step),
            pickup_step=int(pickup_step),
            home_step=int(self.model.steps),
            out_length=float(out),
            return_length=float(self.distance_walked - at_pickup),
            known_optimal_return=known,
            true_optimal_return=self._true_return,
            food=int(got),
            out_route=route,
        )
        self.trips.append(trip)
        self.model.trips.append(trip)
        self.carrying = 0
        self._pickup = None
        self.state = ForagerState.DEPOSIT


def share_at_nest(foragers: list[Forager], sharing: str) -> None:
    """Sharing among the foragers at the nest (see the module docstring).

    Args:
        foragers: The foragers at the nest, in a fixed order.
        sharing: ``"none"``, ``"patches"`` or ``"maps"``.
    """
    if sharing == "none" or len(foragers) < 2:
        return
    best: dict[int, Sighting] = {}
    for f in foragers:
        for i, s in f.known.items():
            old = best.get(i)
            if old is None or (s.step, -s.quantity) > (old.step, -old.quantity):
                best[i] = s
    for f in foragers:
        f.known = dict(sorted(best.items()))
    if sharing == "maps":
        navs = [f.navigator for f in foragers if f.navigator.memory is not None]
        if len(navs) > 1:
            first = navs[0]
            for other in navs[1:]:
                first.share_map(other)
            for other in navs[1:]:
                other.share_map(first)
