"""Physical parameters of the two-layer skin (SI units: m, kg, N/m, s).

The defaults are resolution independent: masses and anchor stiffnesses are given per unit area
and multiplied by each node's share of the surface, while the membrane springs (skin-skin) keep
one stiffness whatever the mesh size (a triangulated membrane's in-plane stiffness depends on the
edge spring constant, not on the edge length). So the same face at every resolution settles to
nearly the same shape.

Anchor stiffness: grid-scale wrinkles appear when a compressed membrane's negative transverse
stiffness (about the membrane spring constant times the compression, per spring) exceeds a
node's anchor stiffness, which shrinks with the node's area: finer meshes wrinkle sooner. The
skin follows its inner layer within a few millimetres (membrane smoothing length
sqrt(k / (2 kappa)) = 2.7 mm).

Buckling: with rest lengths equal to the initial lengths the spring set has no bending
stiffness and wrinkles at grid scale as soon as the skin is compressed (see
shared/reference/skin-physics.md). Two things hold it:
- *skin pre-tension*: the skin-skin rest lengths are ``pretension_ratio`` = 0.8 of the initial
  lengths (none on the lips, ramping up around them: ``springs.pretension_ratios``), so the
  membrane takes 20% of compression before it can buckle;
- *bending* (``bend_modulus_n_m`` = 7e-4 N m, on by default; ``energy.LayerCoupling``): under
  compression nothing else resists a wrinkle at the grid scale but each node's own anchor
  springs, which shrink with the node's area, so with the springs alone the finer the face the
  sooner it folds. A bending modulus is the skin's own (E about 1 MPa, 2 mm thick) and gives the
  same physics at every resolution (``animajaw bench skin --bend-modulus 0`` prints what it
  costs). 0 with no tissue term (below) gives the paper's spring set alone.

With both, the jaw field of ``regions.harmonic_jaw_weights`` and the modioli (``face``), the
default head's skin stays connected over the whole pose envelope (tests/test_head_skin.py walks
every extreme at 5k and 20k nodes in both modes; its bounds and the figures behind each default
are in docs/design-notes.md). The flap springs (``bend_stiffness_n_m`` > 0, e.g. 20 N/m), an
older bending term, are off.

Sliding: the own-anchor spring lies along the normal, so it resists only pushing and pulling,
and the springs to the neighbours' anchors resist the skin sliding over its inner layer only in
proportion to (edge / depth)^2: at the 6 mm depth, about half their stiffness at the head's
3,838-node level and a twentieth at its 60,964-node level. Pressed inwards by the pre-tension,
a compressed own-anchor spring pushes its node sideways, and on the finer levels that wins: the
chin's skin slid off its anchors and settled through the inner layer (12 mm from its generated
shape; 597 nodes under their anchors at 20,611 nodes). The *tissue* term
(``tissue_stiffness_n_m3`` = 1e6 N/m^3, about a 6 kPa shear modulus over the 6 mm layer, in the
range of soft subcutaneous tissue; ``energy.LayerCoupling``) holds each node to its place over its
anchor with a stiffness per area, the same at every resolution.

The generated shape is not exactly the rest state: the simulator first settles the rest pose
(the skin moves about 1 mm towards its anchors, at every level of the default head).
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
        (``energy.LayerCoupling``: D/2 int |lap(skin - anchor) - its rotated rest value|^2); 7e-4 N m
        (E about 1 MPa, 2 mm thick) by default, which keeps fine faces from folding (see above);
        0 is the paper's spring set alone.
    tissue_stiffness_n_m3: the subcutaneous tissue's stiffness per area against the skin moving
        from its place over its inner layer (``energy.LayerCoupling``: kt/2 int |d - R d_rest|^2, d the
        node's offset from its anchor); it holds the skin from sliding over its anchors, which
        the springs do less and less on finer meshes (see above). 0 for the springs alone.
    anchor_stiffness_n_m3: own-anchor spring stiffness per unit of the node's area (N/m per m^2).
    neighbour_anchor_stiffness_n_m3: the same for the springs to the neighbours' anchors (shared
        between the node's neighbours).
    lip_corner_stiffness_n_m: the extra upper-lower lip springs near the corners, N/m.
    lip_corner_fraction: fraction of the mouth half-width, from each corner, that gets them.
    inner_depth_m: the inner layer is the skin offset inwards by this depth.
    pretension_ratio: skin-skin rest length / initial length (1 = no pre-tension).
    lip_relief_m: distance over which the pre-tension ramps from none on the lips to
        ``pretension_ratio`` (see ``springs.pretension_ratios``); 0 for pre-tension everywhere.
    jaw_blend_radius_m: the skull's part of the face farther than this from the jaw regions is
        held to the skull (jaw weight 0); nearer, the weight blends (``regions.harmonic_jaw_weights``).
    jaw_band_in_m: the jaw regions nearer than this to any other region blend too; beyond, the
        lower face goes with the jaw (weight 1).
    throat_decay_m: over the throat the jaw's share falls off over about this distance.
    lip_tie_fraction: the lips' jaw weights are tied across the slit from each corner over this
        fraction of the mouth's half-width (``regions.lip_ties``), and pulled to the lip's own
        weight (upper 0, lower 1) only inside it; 0 for none.
    modiolus_radius_m: the skin within this of each corner of the slit moves as one unit with
        one weight (``face.modiolus``); 0 for none.
    chewing_lip_band_m: in chewing mode, the jaw's core keeps this far from the rigid lips.
    inner_smoothing_m: the inner layer is offset along the vertex normals smoothed over this
        distance (``face.inner_normals``); 0 for the skin's own normals.
    jaw_weight_smoothing_m: the jaw weights are smoothed over this distance at last
        (``face.jaw_field``).
    """

    areal_density_kg_m2: float = 3.3
    skin_stiffness_n_m: float = 60.0
    bend_stiffness_n_m: float = 0.0
    bend_modulus_n_m: float = 7.0e-4
    tissue_stiffness_n_m3: float = 1.0e6
    anchor_stiffness_n_m3: float = 4.0e6
    neighbour_anchor_stiffness_n_m3: float = 4.0e6
    lip_corner_stiffness_n_m: float = 20.0
    lip_corner_fraction: float = 0.35
    inner_depth_m: float = 0.006
    pretension_ratio: float = 0.8
    jaw_blend_radius_m: float = 0.05
    lip_relief_m: float = 0.02
    lip_tie_fraction: float = 0.5
    inner_smoothing_m: float = 0.01
    jaw_weight_smoothing_m: float = 0.025
    jaw_band_in_m: float = 0.01
    throat_decay_m: float = 0.03
    chewing_lip_band_m: float = 0.01
    modiolus_radius_m: float = 0.004

    @classmethod
    def of(cls, **values) -> "SkinParams":
        """The defaults with those of ``values`` that are not None (what the commands' options
        give: an option left out keeps the default)."""
        return cls(**{name: value for name, value in values.items() if value is not None})

    def terms(self) -> str:
        """The terms beyond the paper's springs, in words (benchmarks' headers)."""
        bend = (f"bending modulus {self.bend_modulus_n_m:g} N m" if self.bend_modulus_n_m
                else "no bending term")
        tissue = (f"tissue {self.tissue_stiffness_n_m3:g} N/m^3" if self.tissue_stiffness_n_m3
                  else "no tissue term")
        return f"{bend}, {tissue}"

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
        for name in ("bend_modulus_n_m", "tissue_stiffness_n_m3"):
            value = getattr(self, name)
            if not value >= 0:
                raise ValueError(f"SkinParams: {name} = {value!r}: expected a number >= 0 (0 for none)")
        if not 0 < self.pretension_ratio <= 1:
            raise ValueError(
                f"SkinParams: pretension_ratio = {self.pretension_ratio!r}: expected in (0, 1]"
            )
