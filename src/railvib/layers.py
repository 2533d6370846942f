"""The track as a stack of layers under the rail: each layer one small function, each track form a list of them.

A layer takes what the layers above built (:class:`Stack`: the parts so far and the
node set the next layer hangs from, one node per sleeper or fastening) and adds its
nodes, beams and links (:mod:`railvib.assembly`). The forms (:data:`FORMS`):

* ``ballasted`` (the paper's, Eqs. (19)-(31)): rail - pads (n spring-dampers over
  each pad, Eq. (19)) - sleepers - [under-sleeper pads and their lower node] -
  ballast (to a block with shear links to its neighbours, or to the ground) -
  [ballast mat and its lower node] - subgrade - ground.
* ``slab``: rail - pads - slab beam (Timoshenko, in segments with free joints;
  a sleeper mass is an embedded block, rigidly part of the slab under the
  fastening) - bearings or a continuous elastic layer - ground.

Per-sleeper values come from :class:`railvib.track.Supports` (the base tables with
every [[zone]] applied), so zones reach every layer; a slab element or bearing takes
the value of its nearest sleeper.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import beam
from .assembly import Beam, Links, Nodes, Parts
from .config import Case


@dataclass(frozen=True)
class Stack:
    """What the layers above have built: the parts, and the node set (one node per sleeper) the next layer hangs from."""

    parts: Parts
    top: str


@dataclass(frozen=True)
class Context:
    """What every layer may read: the case, the rail mesh, the per-sleeper values (zones applied)."""

    case: Case
    mesh: "railvib.track.RailMesh"  # noqa: F821
    values: dict[str, np.ndarray]
    hanging: np.ndarray
    gap: np.ndarray

    @property
    def sleeper_x(self) -> np.ndarray:
        return self.mesh.sleeper_x

    def nearest_sleeper(self, x: np.ndarray) -> np.ndarray:
        """The sleeper (0-based) nearest each position [m]: where a slab element or bearing takes its zone values from."""
        s, n = self.case.sleeper.spacing, self.case.sleeper.count
        return np.clip(np.rint(np.asarray(x) / s), 0, n - 1).astype(int)


Layer = Callable[[Context, Stack], Stack]


def _loss(value: float | None, n: int) -> np.ndarray:
    """Loss factors of n links: NaN where none is given (the viscous damping stays in the frequency domain)."""
    return np.full(n, np.nan if value is None else float(value))


def _add(stack: Stack, top: str | None = None, nodes: tuple[Nodes, ...] = (), beams: tuple[Beam, ...] = (), links: tuple[Links, ...] = ()) -> Stack:
    p = stack.parts
    return Stack(Parts(p.nodes + nodes, p.beams + beams, p.links + links), stack.top if top is None else top)


def _column(ctx: Context, stack: Stack, name: str, link: str, mass: np.ndarray, k: np.ndarray, c: np.ndarray, loss: float | None) -> Stack:
    """A node under every sleeper (mass [kg]), hung from the stack's top by a spring-damper (k [N/m], c [N s/m])."""
    n = len(ctx.sleeper_x)
    index = np.arange(n)
    below = Nodes(name, ctx.sleeper_x, mass)
    links = Links(link, stack.top, index, name, index, k, c, _loss(loss, n), index)
    return _add(stack, name, nodes=(below,), links=(links,))


def rail_section(case: Case) -> beam.Section:
    return beam_section(case.rail)


def beam_section(b, youngs_modulus=None, second_moment=None, area=None, mass_per_length=None) -> beam.Section:
    """The Timoshenko section of a [rail] or [slab] table, with any of its numbers replaced (zones)."""
    E = b.youngs_modulus if youngs_modulus is None else youngs_modulus
    I = b.second_moment if second_moment is None else second_moment  # noqa: E741
    A = b.area if area is None else area
    m = b.mass_per_length if mass_per_length is None else mass_per_length
    return beam.Section(EI=E * I, kGA=b.shear_coefficient * E / (2.0 * (1.0 + b.poisson_ratio)) * A, rhoA=m, rhoI=m / A * I)


def rail(ctx: Context) -> Stack:
    """The rail: Timoshenko elements over the mesh, free at both ends."""
    x = ctx.mesh.x
    ne = len(x) - 1
    section = rail_section(ctx.case)
    r = ctx.case.rail
    beam_ = Beam("rail", np.arange(ne), (section,) * ne, r.mass_matrix, np.full(ne, r.loss_factor), np.zeros(ne), np.zeros(ne))
    return Stack(Parts((Nodes("rail", x, np.zeros(len(x)), rotation=True),), (beam_,)), "rail")


def pads(ctx: Context, stack: Stack, lower_set: str, lower: np.ndarray) -> Stack:
    """The rail pads (Eq. (19)): ``pad.springs`` spring-dampers over each pad, each 1/n of the seat's k_p, c_p,
    from the rail nodes under the pad to node ``lower[j]`` of ``lower_set`` (j: the pad spring)."""
    m, v = ctx.mesh, ctx.values
    seat = m.spring_sleeper
    links = Links("pad", "rail", m.spring_node, lower_set, lower, v["pad_stiffness"][seat] * m.spring_weight,
                  v["pad_damping"][seat] * m.spring_weight, _loss(ctx.case.pad.loss_factor, len(seat)), seat)
    return _add(stack, links=(links,))


def sleepers(ctx: Context, stack: Stack) -> Stack:
    """Rigid sleepers (m_s), one node each, on the rail pads."""
    nodes = Nodes("sleeper", ctx.sleeper_x, ctx.values["sleeper_mass"])
    return pads(ctx, _add(stack, "sleeper", nodes=(nodes,)), "sleeper", ctx.mesh.spring_sleeper)


def _padded(table: str, node: str, prefix: str) -> Layer:
    """The layer of an optional per-sleeper table (``[under_sleeper_pad]``, ``[ballast_mat]``): where the case has it, a
    spring-damper under each node of the stack's top to a node of its own (its ``mass``); zone values ``<prefix>_*``."""

    def layer(ctx: Context, stack: Stack) -> Stack:
        given, v = getattr(ctx.case, table), ctx.values
        if given is None:
            return stack
        return _column(ctx, stack, node, table, v[f"{prefix}_mass"], v[f"{prefix}_stiffness"], v[f"{prefix}_damping"], given.loss_factor)

    layer.__doc__ = f"[{table}]: a spring-damper under each sleeper's column to a node of its own (its mass)."
    return layer


under_sleeper_pads = _padded("under_sleeper_pad", "usp", "usp")
"""[under_sleeper_pad]: under each sleeper, to a node of the pad's lower plate."""


def ballast(ctx: Context, stack: Stack) -> Stack:
    """The ballast (Eqs. (22)-(25)): to a block with shear links to its neighbours, or straight to the ground
    (ballast.mass = 0); under a hanging sleeper the spring-damper is a one-sided contact across its gap."""
    b, v = ctx.case.ballast, ctx.values
    n = len(ctx.sleeper_x)
    index = np.arange(n)
    gap = np.where(ctx.hanging, ctx.gap, np.nan)
    k, c, loss = v["ballast_stiffness"], v["ballast_damping"], _loss(b.loss_factor, n)
    if b.mass == 0:
        return _add(stack, links=(Links("ballast", stack.top, index, None, index, k, c, loss, index, gap),))
    blocks = Nodes("ballast", ctx.sleeper_x, v["ballast_mass"])
    links = Links("ballast", stack.top, index, "ballast", index, k, c, loss, index, gap)
    shear = Links("shear", "ballast", index[:-1], "ballast", index[1:], v["shear_stiffness"][:-1], v["shear_damping"][:-1],
                  _loss(None, n - 1), index[:-1])
    return _add(stack, "ballast", nodes=(blocks,), links=(links, shear))


ballast_mats = _padded("ballast_mat", "mat", "mat")
"""[ballast_mat]: under each block, to a node between mat and subgrade."""


def subgrade(ctx: Context, stack: Stack) -> Stack:
    """The subgrade: a spring-damper from each block (or mat node) to the ground (only with ballast blocks)."""
    if ctx.case.ballast.mass == 0:
        return stack
    index = np.arange(len(ctx.sleeper_x))
    v = ctx.values
    links = Links("subgrade", stack.top, index, None, index, v["subgrade_stiffness"], v["subgrade_damping"],
                  _loss(ctx.case.subgrade.loss_factor, len(index)), index)
    return _add(stack, links=(links,))


def bearing_positions(case: Case) -> np.ndarray:
    """Discrete slab bearings [m]: half a spacing in from where each segment was laid from, then every spacing, within the
    segment (of one the rail's start cuts, those on the rail)."""
    spacing = case.slab_support.spacing
    laid = [np.arange(start + 0.5 * spacing, b, spacing) for start, (_, b) in zip(case.slab_segment_starts, case.slab_segments)]
    return np.concatenate([x[x >= a] for x, (a, _) in zip(laid, case.slab_segments)])


def _slab_nodes(ctx: Context, start: float, end: float, bearings: np.ndarray) -> np.ndarray:
    """A segment's nodes: its ends, the rail nodes over it (the pads fasten to the slab below them), the fastening
    centres and the ``bearings`` [m] in it."""
    inside = [x[(x > start) & (x < end)] for x in (ctx.mesh.x, ctx.sleeper_x)]
    xs = np.unique(np.round(np.concatenate([[start, end], *inside, bearings]), 12))
    return xs[(xs >= start - 1e-9) & (xs <= end + 1e-9)]  # the ends as rounded; the line's bearings in the segment


def _held_segments(ctx: Context, bearings: np.ndarray) -> list[tuple[float, float]]:
    """The slab segments that something holds: a bearing, the continuous layer or a rail pad over them. A travelling
    window's end may cut off a piece of a segment with none (a free body: it would make K singular and move nothing)."""
    case = ctx.case
    if case.slab_support.kind == "continuous":
        return case.slab_segments
    held = np.concatenate([ctx.mesh.x[ctx.mesh.spring_node], bearings])
    return [(a, b) for a, b in case.slab_segments if np.any((held >= a - 1e-9) & (held <= b + 1e-9))]


def slab(ctx: Context, stack: Stack) -> Stack:
    """[slab]: Timoshenko segments with free joints; the pads fasten each rail node to the slab node under it,
    an embedded block's mass (sleeper.mass > 0) sits on the slab node under the fastening's centre."""
    case, v = ctx.case, ctx.values
    bearings = bearing_positions(case) if case.slab_support.kind == "discrete" else np.empty(0)
    segments = [_slab_nodes(ctx, a, b, bearings) for a, b in _held_segments(ctx, bearings)]
    x = np.concatenate(segments)
    starts = np.cumsum([0, *(len(s) for s in segments)])[:-1]
    first = np.concatenate([s + np.arange(len(seg) - 1) for s, seg in zip(starts, segments)])
    middle = ctx.nearest_sleeper(0.5 * (x[first] + x[first + 1]))
    sections = tuple(beam_section(case.slab, *(v[f"slab_{k}"][i] for k in ("youngs_modulus", "second_moment", "area", "mass_per_length")))
                     for i in middle)
    foundation = np.zeros((2, len(first)))
    support = case.slab_support
    if support.kind == "continuous":
        foundation = np.array([v["slab_support_stiffness"][middle], v["slab_support_damping"][middle]])
    loss = np.nan if support.loss_factor is None else support.loss_factor
    # the continuous layer's force into the ground per fastening bay: the nodes nearest each fastening
    beam_ = Beam("slab", first, sections, case.slab.mass_matrix, np.full(len(first), case.slab.loss_factor), *foundation, loss,
                 ctx.nearest_sleeper(x))
    centre = np.searchsorted(x, ctx.sleeper_x - 1e-9)
    mass = np.zeros(len(x))
    np.add.at(mass, centre, ctx.values["sleeper_mass"])
    lower = np.searchsorted(x, ctx.mesh.x[ctx.mesh.spring_node] - 1e-9)
    stack = pads(ctx, _add(stack, "slab", nodes=(Nodes("slab", x, mass, rotation=True),), beams=(beam_,)), "slab", lower)
    if support.kind == "continuous":
        return stack
    at = bearings
    index = np.searchsorted(x, at - 1e-9)
    near = ctx.nearest_sleeper(at)
    bearings = Links("bearing", "slab", index, None, index, v["slab_support_stiffness"][near], v["slab_support_damping"][near],
                     _loss(support.loss_factor, len(at)), np.arange(len(at)))
    return _add(stack, links=(bearings,))


FORMS: dict[str, tuple[Layer, ...]] = {
    "ballasted": (sleepers, under_sleeper_pads, ballast, ballast_mats, subgrade),
    "slab": (slab,),
}
"""The layers under the rail of each track.form, top down: a new layer is one function and one entry."""


def slab_support_per_metre(case: Case) -> tuple[float, float]:
    """The slab support's stiffness [N/m per m] and damping [N s/m per m] under a metre of slab: a bearing's over their
    spacing, or the continuous layer's."""
    support = case.slab_support
    if support.kind == "discrete":
        return support.stiffness / support.spacing, support.damping / support.spacing
    return support.stiffness, support.damping


def bay_chain(case: Case) -> tuple[list[float], list[float], list[bool]]:
    """One bay of the base track as a chain to the ground: (masses [kg], springs [N/m], light), spring i below mass i.

    The rail over one spacing on its pad, then every layer's mass and spring per sleeper; on slab
    track the slab over one spacing on its share of the support. ``light`` marks the nodes under an
    under-sleeper pad or a ballast mat. Its modes name the receptance's peaks.
    """
    s = case.sleeper.spacing
    masses, springs, light = [case.rail.mass_per_length * s], [case.pad.stiffness], [False]
    if case.track.form == "slab":
        per_metre = slab_support_per_metre(case)[0]
        return masses + [case.slab.mass_per_length * s + case.sleeper.mass], springs + [per_metre * s], light + [False]
    chain = [(case.sleeper.mass, False)]  # (mass, light) of each node below the pad, each hung on the spring before it
    if case.under_sleeper_pad is not None:
        springs.append(case.under_sleeper_pad.stiffness)
        chain.append((case.under_sleeper_pad.mass, True))
    springs.append(case.ballast.vertical_stiffness)
    if case.ballast.mass > 0:
        chain.append((case.ballast.mass, False))
        if case.ballast_mat is not None:
            springs.append(case.ballast_mat.stiffness)
            chain.append((case.ballast_mat.mass, True))
        springs.append(case.subgrade.stiffness)
    masses += [m for m, _ in chain]
    light += [flag for _, flag in chain]
    return masses, springs, light


def parts(ctx: Context) -> Parts:
    """The case's track as parts: the rail, then its form's layers."""
    stack = rail(ctx)
    for layer in FORMS[ctx.case.track.form]:
        stack = layer(ctx, stack)
    return stack.parts
