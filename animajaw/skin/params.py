"""Physical parameters of the two-layer skin (SI units: m, kg, N/m, s).

The defaults are resolution independent: masses and anchor stiffnesses are given per unit area
and multiplied by each node's share of the surface, while the membrane springs (skin-skin) keep
one stiffness whatever the mesh size (a triangulated membrane's in-plane stiffness depends on the
edge spring constant, not on the edge length). So the same face at 1k and 20k nodes settles to
nearly the same shape.

Anchor stiffness: grid-scale wrinkles appear when a compressed membrane's negative transverse
stiffness (about the membrane spring constant times the compression, per spring) exceeds a
node's anchor stiffness, which shrinks with the node's area: finer meshes wrinkle sooner. At
1e6 N/m^3 the 20k-node face buckled under the chin while chewing (Newton stalled, measured);
4e6 N/m^3 holds to 10 degrees at 20k nodes. The skin then follows its inner layer within a few
millimetres (membrane smoothing length sqrt(k / (2 kappa)) = 2.7 mm).

Buckling: with rest lengths equal to the initial lengths the spring set has no bending
stiffness and wrinkles at grid scale as soon as the skin is compressed (see
shared/reference/skin-physics.md; measured here too: negative Hessian eigenvalues under the
chin at 1.5 degrees and Newton stalling). animajaw uses *skin pre-tension*: the skin-skin rest
lengths are ``pretension_ratio`` = 0.8 of the initial lengths (none on the lips, ramping up
around them: ``springs.pretension_ratios``), so the membrane is under tension and takes 20% of
compression before it can buckle. When the mouth opens wide the chin swings back towards the
neck and compresses the skin under it: with 0.9 it folded from about 24 degrees of hinge (open
mode, together with the region and blending faults fixed in ``headgen``, ``regions`` and
``model``); with 0.8 it holds out to the envelope's extremes (37 degrees at both ends of the
coupled translation, protrusion, lateral shift at half opening) at 900 and 5k nodes (measured;
tests/test_skin_physics.py). The optional bending term, "flap" springs across every
interior edge joining the two opposite vertices (``bend_stiffness_n_m`` > 0, e.g. 20 N/m), is
off by default: it did not change the tested range and costs 60% more time per frame
(measured: 47 against 29 ms at 5k nodes). With or without it, full
opening combined with the full +-10 mm lateral shift folded at the mouth corners from 34-35
degrees at 5k nodes; the envelope's lateral bounds now narrow with opening (+-4 mm at 37 degrees,
``kinematics.envelope.PHYSIOLOGICAL``), and the whole envelope holds at 900 and 5k nodes
(tested). Finer faces fold at wide opening: 10k nodes from 30.5 degrees of hinge, 20k from 20
(measured along the envelope's widest opening, open mode; chewing mode at 20k from 12.5). The
cause: a membrane of springs has no bending stiffness, so under compression nothing resists a
wrinkle at the grid scale but the node's own anchor springs, which shrink with the node's area.
The kinematic inner layer is itself strained where the jaw weight changes (an anchor partly
carried turns by its weight times the hinge angle: |grad w| ~ 20-30 /m under the chin and at the
jaw line, anchor edges compressed to 5% and stretched 8x at 28 degrees at 10k nodes), and the
skin follows it into folds. Neither the flap springs, stiffer anchors (8e6: from 27.5 degrees),
smoothed anchor normals nor a narrower blend cured it; a wider blend (0.07-0.09 m) does at 10k
but leaves the chin carried at only 38-53 % of the jaw's motion (72 % now). What cures it is
bending: ``bend_modulus_n_m`` = 7e-4 (``energy.Bending``) keeps the 10k and 20k faces free of
folds to the widest opening in open mode (tested at 10k), at about twice the cost per frame; the
mouth corners, the tips of the slit, then carry the largest stretch (4.1x at 10k, 2.6x at 20k),
and the chewing mode's sealed lips stretch past 4x from 7 degrees at 20k (measured). It is off
by default: the paper's spring set alone, validated to 5k nodes. The generated shape is therefore not exactly the
rest state: the simulator first settles the rest pose (the skin moves about 2 mm towards its
anchors).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SkinParams:
    """Spring-mass parameters.

    areal_density_kg_m2: skin mass per area (about 1100 kg/m^3 x 3 mm).
    skin_stiffness_n_m: each skin-skin (neighbour) spring, N/m.
    bend_stiffness_n_m: each flap (bending) spring, N/m; 0 (default) leaves them out.
    bend_modulus_n_m: bending modulus D (N m) of the skin relative to its inner layer
        (``energy.Bending``: D/2 int |lap(skin - anchor) - its rotated rest value|^2); 0 (default)
        is the paper's spring set alone. 7e-4 N m (E about 1 MPa, 2 mm thick) removes the folds
        of finer faces (measured: see below), at about twice the cost per frame.
    anchor_stiffness_n_m3: own-anchor spring stiffness per unit of the node's area (N/m per m^2).
    neighbour_anchor_stiffness_n_m3: the same for the springs to the neighbours' anchors (shared
        between the node's neighbours).
    lip_corner_stiffness_n_m: the extra upper-lower lip springs near the corners, N/m.
    lip_corner_fraction: fraction of the mouth half-width, from each corner, that gets them.
    inner_depth_m: the inner layer is the skin offset inwards by this depth.
    pretension_ratio: skin-skin rest length / initial length (1 = no pre-tension).
    lip_relief_m: distance over which the pre-tension ramps from none on the lips to
        ``pretension_ratio`` (see ``springs.pretension_ratios``); 0 for pre-tension everywhere.
    jaw_blend_radius_m: distance over which the anchors' jaw weight blends from skull (0) to jaw
        (1) across region boundaries (mouth corners, jaw line, under the chin).
    """

    areal_density_kg_m2: float = 3.3
    skin_stiffness_n_m: float = 60.0
    bend_stiffness_n_m: float = 0.0
    bend_modulus_n_m: float = 7.0e-4
    anchor_stiffness_n_m3: float = 4.0e6
    neighbour_anchor_stiffness_n_m3: float = 4.0e6
    lip_corner_stiffness_n_m: float = 20.0
    lip_corner_fraction: float = 0.35
    inner_depth_m: float = 0.006
    pretension_ratio: float = 0.8
    jaw_blend_radius_m: float = 0.05
    lip_relief_m: float = 0.02
    lip_tie_fraction: float = 0.35
    inner_smoothing_m: float = 0.01

    def __post_init__(self):
        for name in (
            "areal_density_kg_m2",
            "skin_stiffness_n_m",
            "anchor_stiffness_n_m3",
            "inner_depth_m",
            "pretension_ratio",
        ):
            value = getattr(self, name)
            if not value > 0:
                raise ValueError(f"SkinParams: {name} = {value!r}: expected a positive number")
        if not 0 < self.pretension_ratio <= 1:
            raise ValueError(
                f"SkinParams: pretension_ratio = {self.pretension_ratio!r}: expected in (0, 1]"
            )
