"""Energy, forces and the sparse Hessian of a spring network over its free nodes (vectorised),
optionally with the skin's coupling to its inner layer beyond the springs (:class:`LayerCoupling`:
bending and tissue; the skin model adds it unless both are 0).

For a spring joining points a and b with l = x_a - x_b, rest length r and stiffness k:

    E = k/2 (|l| - r)^2,   f_a = -k (|l| - r) l / |l| = -f_b      (the paper's eq. 3)

and the force on node i sums its springs (eq. 4). The Hessian block of a spring is

    K = k [ uu^T + (1 - r/|l|) (I - uu^T) ],   u = l / |l|,

added to (a, a) and (b, b) and subtracted from (a, b) and (b, a). The "projected" Hessian
clamps (1 - r/|l|) at 0 for compressed springs, so every block is positive semi-definite and
the sum (with the anchors holding every node) is positive definite: Newton directions are
then always descent directions.

Only springs with at least one free end matter; kinematic points enter as fixed positions. The
block sparsity pattern and the sparse matrix that scatters spring blocks into it are built
once, so each assembly is one sparse-dense product.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from animajaw.skin.springs import SpringNetwork

_EPS_M = 1e-12
#: (xx, xy, xz, yy, yz, zz) -> row-major 3x3
_SYM_TO_FULL = np.array([0, 1, 2, 1, 3, 4, 2, 4, 5])


class SpringSystem:
    """Springs of ``network`` acting on the free skin nodes ``free`` (indices into skin nodes).

    Positions are passed as the full point array ``x_all`` (2n, 3) (skin then anchors); the
    free coordinates are ``x_all[free]``. Forces and gradients are (n_free, 3) arrays in N.
    """

    def __init__(self, network: SpringNetwork, free: np.ndarray):
        self.network = network
        self.n_all = 2 * network.n_skin
        self.free = np.asarray(free, dtype=np.int64)
        self.n_free = self.free.size
        slot = np.full(self.n_all, -1, dtype=np.int64)
        slot[self.free] = np.arange(self.n_free)
        fa, fb = slot[network.a], slot[network.b]
        active = (fa >= 0) | (fb >= 0)
        self.a, self.b = network.a[active], network.b[active]
        self.rest, self.k = network.rest_m[active], network.k_n_m[active]
        self.fa, self.fb = fa[active], fb[active]
        m = self.a.size
        rows = np.concatenate([np.flatnonzero(self.fa >= 0), np.flatnonzero(self.fb >= 0)])
        cols = np.concatenate([self.fa[self.fa >= 0], self.fb[self.fb >= 0]])
        vals = np.concatenate([np.ones(np.count_nonzero(self.fa >= 0)),
                               -np.ones(np.count_nonzero(self.fb >= 0))])
        # incidence^T: (n_free, m); force on free nodes = -G^T-weighted sum of spring vectors
        self._incidence_t = sp.csr_matrix((vals, (cols, rows)), shape=(self.n_free, m))
        self._build_pattern()
        self.n_skin = network.n_skin
        self._coupling = None

    @property
    def coupling(self) -> "LayerCoupling | None":
        return self._coupling

    def set_coupling(self, coupling: "LayerCoupling | None") -> None:
        """Add the bending and tissue energy (see :class:`LayerCoupling`) to the springs'; None
        removes it. Its Hessian D L^T A^-1 L + kt A is constant and stays apart from the springs' block pattern
        (``hessian`` adds it on request, ``product`` applies it per coordinate): merged into
        the springs' 3x3 blocks it would triple their number (two-ring stencil), and both the
        assembly and the products of every Newton step with it."""
        self._coupling = coupling
        if coupling is not None:
            self._coupling_qff = coupling.q[self.free][:, self.free].tocsr()

    # -- pattern --------------------------------------------------------------------------
    def _build_pattern(self):
        fa, fb = self.fa, self.fb
        m = fa.size
        spring = np.arange(m)
        both = (fa >= 0) & (fb >= 0)
        r = [fa[fa >= 0], fb[fb >= 0], fa[both], fb[both]]
        c = [fa[fa >= 0], fb[fb >= 0], fb[both], fa[both]]
        s = [spring[fa >= 0], spring[fb >= 0], spring[both], spring[both]]
        sign = [np.ones(len(r[0])), np.ones(len(r[1])), -np.ones(len(r[2])), -np.ones(len(r[3]))]
        r, c, s, sign = (np.concatenate(v) for v in (r, c, s, sign))
        n = self.n_free
        key = r * n + c
        uniq, block_of = np.unique(key, return_inverse=True)
        self._block_rows = uniq // n
        self._block_cols = uniq % n
        self._scatter = sp.csr_matrix((sign, (block_of, s)), shape=(uniq.size, m))
        counts = np.bincount(self._block_rows, minlength=n)
        self._indptr = np.concatenate([[0], np.cumsum(counts)])
        # uniq is sorted by (row, col), which is BSR order already
        self.n_blocks = uniq.size
        self.diagonal_blocks = np.flatnonzero(self._block_rows == self._block_cols)

    # -- evaluation -----------------------------------------------------------------------
    def _geometry(self, x_all):
        d = x_all[self.a] - x_all[self.b]
        length = np.sqrt(np.einsum("ij,ij->i", d, d))
        return d, np.maximum(length, _EPS_M)

    def _offsets(self, x_all):
        n = self.n_skin
        return x_all[:n] - x_all[n:2 * n]

    def energy(self, x_all: np.ndarray) -> float:
        """Elastic energy (J) of the active springs (and the coupling, if set)."""
        return self.energy_and_forces(x_all)[0]

    def forces(self, x_all: np.ndarray) -> np.ndarray:
        """Forces on the free nodes, (n_free, 3) N (eq. 4, plus the coupling if set)."""
        return self.energy_and_forces(x_all)[1]

    def energy_and_forces(self, x_all: np.ndarray, keep_geometry: bool = False):
        """(energy J, forces (n_free, 3) N); with keep_geometry also the spring vectors and
        lengths, to pass to ``hessian`` at the same positions."""
        d, length = self._geometry(x_all)
        e = length - self.rest
        w = (self.k * e / length)[:, None] * d
        energy = float(0.5 * np.einsum("i,i,i->", self.k, e, e))
        force = -(self._incidence_t @ w)
        off = None
        if self._coupling is not None:
            off = self._coupling.residual(self._offsets(x_all), x_all[self.n_skin:2 * self.n_skin])
            energy += self._coupling.energy(off)
            force -= self._coupling.gradient(off)[self.free]
        if keep_geometry:
            return energy, force, (d, length, off)
        return energy, force

    def energy_change(self, geometry_old, geometry_new) -> float:
        """E(new) - E(old) (J) from the (vectors, lengths) that ``energy_and_forces`` kept at
        two positions, computed without subtracting the two totals: near rest a Newton step
        lowers the energy by less than the rounding of the total, which a line search on
        totals cannot see.
        dl = (|l'|^2 - |l|^2) / (|l'| + |l|), dE = k/2 dl (|l'| + |l| - 2 r) per spring."""
        d0, l0, o0 = geometry_old
        d1, l1, o1 = geometry_new
        dd = d1 - d0
        dl = np.einsum("ij,ij->i", dd, d0 + d1) / (l0 + l1)
        change = float(0.5 * np.einsum("i,i,i->", self.k, dl, l0 + l1 - 2.0 * self.rest))
        if self._coupling is not None:  # the quadratic term's change, without subtracting totals
            change += self._coupling.energy_change(o0, o1)
        return change

    def stretch(self, x_all: np.ndarray, rest_override=None) -> np.ndarray:
        """Length / rest length of each active spring."""
        _, length = self._geometry(x_all)
        return length / np.maximum(self.rest if rest_override is None else rest_override, _EPS_M)

    def hessian(self, x_all: np.ndarray, project: bool = True, geometry=None,
                coupling: bool = True) -> sp.spmatrix:
        """Hessian of the energy w.r.t. the free coordinates, (3 n_free, 3 n_free): BSR of
        the springs, plus the coupling's constant part when one is set and ``coupling``
        (then a CSR sum). The Newton solver takes the springs' part alone and applies the
        coupling's part with ``product``.

        project=True clamps the transverse term of compressed springs at 0 (PSD blocks).
        geometry: the (vectors, lengths) that ``energy_and_forces`` kept at ``x_all``."""
        d, length = self._geometry(x_all) if geometry is None else geometry[:2]
        ut = (d / length[:, None]).T.copy()  # (3, m): contiguous rows are faster here
        t = 1.0 - self.rest / length
        if project:
            t = np.maximum(t, 0.0)
        a = self.k * (1.0 - t)  # along the spring, on top of the isotropic part
        b = self.k * t  # isotropic (transverse) part
        au = a * ut
        # the 6 distinct entries of each symmetric block, scattered in one product
        six = np.empty((6, ut.shape[1]))
        np.multiply(au[0], ut[0], out=six[0])
        six[0] += b
        np.multiply(au[0], ut[1], out=six[1])
        np.multiply(au[0], ut[2], out=six[2])
        np.multiply(au[1], ut[1], out=six[3])
        six[3] += b
        np.multiply(au[1], ut[2], out=six[4])
        np.multiply(au[2], ut[2], out=six[5])
        six[5] += b
        # C order: a Fortran-ordered data array makes every BSR product copy it first
        data = np.ascontiguousarray((self._scatter @ six.T)[:, _SYM_TO_FULL]).reshape(-1, 3, 3)
        n3 = 3 * self.n_free
        h = sp.bsr_matrix((data, self._block_cols, self._indptr), shape=(n3, n3))
        if coupling and self._coupling is not None:
            return (h.tocsr() + sp.kron(self._coupling_qff, sp.identity(3), format="csr")).tocsr()
        return h

    def product(self, h_springs: sp.bsr_matrix):
        """v -> H v for the full Hessian from the springs' part ``h_springs`` (``hessian(...,
        coupling=False)``): the coupling's constant scalar matrix is applied to the three
        coordinates at once."""
        if self._coupling is None:
            return lambda v: h_springs @ v
        q = self._coupling_qff
        return lambda v: h_springs @ v + (q @ v.reshape(-1, 3)).ravel()

    def diagonal_blocks_of(self, h_springs: sp.bsr_matrix) -> np.ndarray:
        """(n_free, 3, 3) diagonal blocks of the full Hessian (the coupling's diagonal added)."""
        blocks = h_springs.data[self.diagonal_blocks].copy()
        if self._coupling is not None:
            blocks += self._coupling_qff.diagonal()[:, None, None] * np.eye(3)
        return blocks

    def scalar_stiffness(self, x_all: np.ndarray) -> sp.csr_matrix:
        """The isotropic part of the Hessian: (n_free, n_free) SPD, one weight per spring, the
        mean of its block's eigenvalues k (1 + 2 max(0, 1 - r/|l|)) / 3 at ``x_all``, laid out
        like a graph Laplacian (plus the kinematic ends on the diagonal). Factored once, it
        preconditions the Newton systems for all three coordinates at once: it captures the
        long-wavelength membrane modes that make block Jacobi need more CG iterations on finer
        meshes (the matrix of Liu et al. 2013's global step, weighted)."""
        _, length = self._geometry(x_all)
        w = self.k * (1.0 + 2.0 * np.maximum(1.0 - self.rest / length, 0.0)) / 3.0
        fa, fb = self.fa, self.fb
        both = (fa >= 0) & (fb >= 0)
        rows = np.concatenate([fa[fa >= 0], fb[fb >= 0], fa[both], fb[both]])
        cols = np.concatenate([fa[fa >= 0], fb[fb >= 0], fb[both], fa[both]])
        vals = np.concatenate([w[fa >= 0], w[fb >= 0], -w[both], -w[both]])
        n = self.n_free
        out = sp.csr_matrix((vals, (rows, cols)), shape=(n, n))
        return out if self._coupling is None else (out + self._coupling_qff).tocsr()

    def node_stiffness(self) -> np.ndarray:
        """Sum of the stiffnesses of the springs at each free node, (n_free,) N/m."""
        out = np.zeros(self.n_free)
        np.add.at(out, self.fa[self.fa >= 0], self.k[self.fa >= 0])
        np.add.at(out, self.fb[self.fb >= 0], self.k[self.fb >= 0])
        if self._coupling is not None:
            out += self._coupling_qff.diagonal()
        return out


class LayerCoupling:
    """The skin's coupling to its inner layer beyond the springs: bending and tissue. With
    d = skin node - its own anchor (n, 3), lap = A^-1 L (L the cotangent Laplacian of the
    generated skin, A the vertex areas),

        E = D/2 sum_i A_i |lap(d)_i - R_i lap(d_rest)_i|^2 + kt/2 sum_i A_i |d_i - R_i d_rest_i|^2,

    R_i the rotation of node i's inner layer: the rotation the jaw pose gives its anchor when
    the skin model knows it (``prime``), else the polar factor of its anchors' one-ring against
    the rest one-ring, computed once per kinematic state. Both terms are zero at the generated
    shape and under any rigid motion of a neighbourhood with its anchors.

    - Bending (modulus D) grows as the fourth power of the wavenumber of a wrinkle, which the
      springs (no bending stiffness) cannot resist on fine meshes.
    - Tissue (stiffness kt per area): the subcutaneous layer's resistance to the skin sliding
      over its inner layer. The springs' own resistance to that comes from the springs to the
      neighbours' anchors, and falls as (edge / depth)^2 on finer meshes, where those springs
      stand nearly along the normal; without it the finer levels' pre-tensioned skin slides off
      its anchors and snaps through its inner layer.

    The Hessian, D L^T A^-1 L + kt A, is constant."""

    def __init__(self, lap: sp.csr_matrix, area: np.ndarray, offsets_rest: np.ndarray,
                 anchors_rest: np.ndarray, edges: np.ndarray, modulus: float, tissue: float = 0.0):
        self.lap = sp.csr_matrix(lap)
        self.lap_t = self.lap.T.tocsr()
        self.area = np.asarray(area, dtype=float)
        self.modulus = float(modulus)
        self.tissue = float(tissue)
        self.q = (self.modulus * (self.lap_t @ sp.diags(1.0 / self.area) @ self.lap)
                  + sp.diags(self.tissue * self.area)).tocsr()
        self.offsets_rest = np.asarray(offsets_rest, dtype=float)
        self.target_rest = (self.lap @ self.offsets_rest) / self.area[:, None]  # lap(d_rest)
        e = np.asarray(edges)
        self._ei = np.concatenate([e[:, 0], e[:, 1]])
        self._ej = np.concatenate([e[:, 1], e[:, 0]])
        self._rest_edges = anchors_rest[self._ej] - anchors_rest[self._ei]
        n = len(area)
        self._gather = sp.csr_matrix((np.ones(self._ei.size), (self._ei, np.arange(self._ei.size))),
                                     shape=(n, self._ei.size))
        self._anchors = None
        self._target = None  # (2n, 3): A_i R_i lap(d_rest)_i over R_i d_rest_i

    def _turn(self, rotations: np.ndarray) -> np.ndarray:
        return np.vstack([self.area[:, None] * np.einsum("nij,nj->ni", rotations, self.target_rest),
                          np.einsum("nij,nj->ni", rotations, self.offsets_rest)])

    def prime(self, anchors: np.ndarray, rotations: np.ndarray) -> None:
        """Give the rotations R_i (n, 3, 3) of the inner layer at ``anchors`` when they are known
        (the skin model knows them from the jaw pose); ``targets`` then uses them instead of the
        one-rings' polar decomposition (an SVD per node, costly every frame)."""
        self._anchors = np.array(anchors, dtype=float)
        self._target = self._turn(rotations)

    def targets(self, anchors: np.ndarray) -> np.ndarray:
        """(2n, 3): A_i R_i lap(d_rest)_i over R_i d_rest_i for the anchors' current positions
        (cached; see ``prime``)."""
        if self._anchors is not None and np.array_equal(anchors, self._anchors):
            return self._target
        cur = anchors[self._ej] - anchors[self._ei]
        outer = np.einsum("ei,ej->eij", cur, self._rest_edges).reshape(-1, 9)
        cov = (self._gather @ outer).reshape(-1, 3, 3)
        u, _, vt = np.linalg.svd(cov)
        det = np.linalg.det(u @ vt)
        u[:, :, 2] *= np.where(det < 0, -1.0, 1.0)[:, None]
        rot = u @ vt
        self._anchors = anchors.copy()
        self._target = self._turn(rot)
        return self._target

    def residual(self, offsets: np.ndarray, anchors: np.ndarray) -> np.ndarray:
        """(2n, 3): the bending residual L d - A R lap(d_rest) over the tissue's d - R d_rest."""
        return np.vstack([self.lap @ offsets, offsets]) - self.targets(anchors)

    def _weights(self) -> np.ndarray:
        return np.concatenate([self.modulus / self.area, self.tissue * self.area])

    def energy(self, r: np.ndarray) -> float:
        return float(0.5 * np.einsum("ij,ij,i->", r, r, self._weights()))

    def gradient(self, r: np.ndarray) -> np.ndarray:
        """dE/dd (n, 3): D L^T A^-1 r_bend + kt A r_tissue (the force on the skin nodes is minus
        this)."""
        n = len(self.area)
        return (self.modulus * (self.lap_t @ (r[:n] / self.area[:, None]))
                + (self.tissue * self.area)[:, None] * r[n:])

    def energy_change(self, r0: np.ndarray, r1: np.ndarray) -> float:
        return float(0.5 * np.einsum("ij,ij,i->", r1 - r0, r1 + r0, self._weights()))
