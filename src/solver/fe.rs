//! Finite-element slabs and concrete base sections: Euler–Bernoulli beam elements (cubic
//! Hermite shape functions) with a node at every spring (fastener, CA mortar, subgrade) and at
//! both free ends of each body.
//!
//! The paper (Zhang, Burrow & Zhou) writes the slabs and bases as free–free beams expanded in
//! their own modes (eq. 3–6). Their modal sums converge slowly for the forces of stiff
//! discrete springs: the CA mortar (≈ 2.2 GN/m per spring) localises the slab's deflection
//! over ≈ 0.34 m, shorter than a fastener bay, which a handful of free–free modes cannot
//! represent. With a node at every spring the beam element is exact for the static response to
//! the spring forces and the consistent self-weight load (the Hermite cubic is the exact
//! solution of EI w'''' = 0 between loads), so the spring forces converge by construction.
//! The mass is lumped (HRZ: m h/2 per end, rotary m h³/78, a diagonal matrix) or, with
//! `solver.fe_mass = "consistent"`, the consistent mass of the same shape functions
//! ([`beam_consistent_mass`]).
//!
//! Displacements are positive downward, rotations θ = dw/dx.

/// A symmetric positive definite band matrix (lower band with the diagonal) and its in-place
/// Cholesky factorisation L Lᵀ.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// Order.
    pub n: usize,
    /// Half bandwidth: entries (i, j) with |i − j| ≤ w.
    pub w: usize,
    /// Row i holds columns i − w ..= i at `a[i (w + 1) + (j + w − i)]`.
    pub a: Vec<f64>,
    /// After `factor`: Lᵀ by rows (row i holds L(i + k, i) at `ut[i (w + 1) + k]`, k = 1..=w)
    /// and 1/L(i, i) at k = 0, for a backward sweep made of dot products.
    pub ut: Vec<f64>,
}

impl Band {
    /// A zero matrix.
    pub fn zeros(n: usize, w: usize) -> Self {
        Self { n, w, a: vec![0.0; n * (w + 1)], ut: Vec::new() }
    }

    #[inline]
    fn idx(&self, i: usize, j: usize) -> usize {
        debug_assert!(j <= i && i - j <= self.w);
        i * (self.w + 1) + (j + self.w - i)
    }

    /// Become a copy of the unfactorised matrix `other`, reusing this matrix's storage (the
    /// factor, if any, is dropped).
    pub fn assign_unfactored(&mut self, other: &Band) {
        self.n = other.n;
        self.w = other.w;
        self.a.clear();
        self.a.extend_from_slice(&other.a);
        self.ut.clear();
    }

    /// Entry (i, j) of the symmetric matrix.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        if i - j > self.w {
            0.0
        } else {
            self.a[self.idx(i, j)]
        }
    }

    /// Add v to entry (i, j) (and, by symmetry, (j, i)).
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        assert!(i - j <= self.w, "entry ({i}, {j}) outside the band {}", self.w);
        let k = self.idx(i, j);
        self.a[k] += v;
    }

    /// y += A x for the (unfactored) symmetric matrix.
    pub fn mul_add(&self, x: &[f64], y: &mut [f64]) {
        let w = self.w;
        for i in 0..self.n {
            let j0 = i.saturating_sub(w);
            let row = &self.a[i * (w + 1) + (j0 + w - i)..(i + 1) * (w + 1)];
            let mut s = 0.0;
            for (k, &aij) in row.iter().enumerate() {
                let j = j0 + k;
                s += aij * x[j];
                if j < i {
                    y[j] += aij * x[i];
                }
            }
            y[i] += s;
        }
    }

    /// Factorise in place (A = L Lᵀ). Fails with the row at which A is not positive definite.
    pub fn factor(&mut self) -> Result<(), usize> {
        self.factor_rows(0)?;
        // The factor's storage is reused when the matrix is refactorised in place.
        let mut ut = std::mem::take(&mut self.ut);
        ut.clear();
        ut.resize(self.n * (self.w + 1), 0.0);
        self.ut = ut;
        self.transpose_rows(0);
        Ok(())
    }

    /// Refactorise in place after rows `r0` .. n of the matrix changed: `self` is the factor
    /// of the matrix before the change, `changed` the matrix after it (unfactored; its rows
    /// before `r0` must be those of the matrix `self` factorises). Row i of L depends only on
    /// rows 0 ..= i of A, so rows before `r0` are kept and the others are computed by the
    /// operations of [`Band::factor`]: the result has the bits of a full factorisation of
    /// `changed`. Fails like [`Band::factor`].
    pub fn refactor_from(&mut self, r0: usize, changed: &Band) -> Result<(), usize> {
        let wp = self.w + 1;
        assert!(
            changed.n == self.n && changed.w == self.w && self.ut.len() == self.n * wp && r0 <= self.n,
            "refactor_from needs a factorised matrix and a changed one of the same order and band"
        );
        self.a[r0 * wp..].copy_from_slice(&changed.a[r0 * wp..]);
        self.factor_rows(r0)?;
        self.transpose_rows(r0.saturating_sub(self.w));
        Ok(())
    }

    /// Rows `r0` .. n of the Cholesky factor, in place (rows before `r0` already factorised).
    fn factor_rows(&mut self, r0: usize) -> Result<(), usize> {
        let w = self.w;
        let wp = w + 1;
        for i in r0..self.n {
            let j0 = i.saturating_sub(w);
            for j in j0..=i {
                // s = a_ij − Σ_{k < j} L_ik L_jk over the common band.
                let k0 = j0.max(j.saturating_sub(w));
                let mut s = self.a[i * wp + (j + w - i)];
                for k in k0..j {
                    s -= self.a[i * wp + (k + w - i)] * self.a[j * wp + (k + w - j)];
                }
                if j == i {
                    if !(s > 0.0) || !s.is_finite() {
                        return Err(i);
                    }
                    self.a[i * wp + w] = s.sqrt();
                } else {
                    self.a[i * wp + (j + w - i)] = s / self.a[j * wp + w];
                }
            }
        }
        Ok(())
    }

    /// Rows `r0` .. n of `ut` (Lᵀ by rows and 1/L(i, i)) from the factor in `a`; `ut` has
    /// its full length and zeros outside the band.
    fn transpose_rows(&mut self, r0: usize) {
        let w = self.w;
        let wp = w + 1;
        for i in r0..self.n {
            self.ut[i * wp] = 1.0 / self.a[i * wp + w];
            for k in 1..=w.min(self.n - 1 - i) {
                self.ut[i * wp + k] = self.a[(i + k) * wp + (w - k)];
            }
        }
    }

    /// Solve A x = b in place with `self` factorised and `a` the matrix before factorisation,
    /// with one step of iterative refinement (the CA springs make the matrix stiff: ~1e10).
    pub fn solve_refined(&self, a: &Band, b: &mut [f64], work: &mut Vec<f64>) {
        work.clear();
        work.extend_from_slice(b);
        self.solve(b);
        let mut ax = vec![0.0; self.n];
        a.mul_add(b, &mut ax);
        for (w, y) in work.iter_mut().zip(&ax) {
            *w -= y;
        }
        self.solve(work);
        for (x, d) in b.iter_mut().zip(work.iter()) {
            *x += d;
        }
    }

    /// Solve A x = b in place with the factorised matrix (two sweeps of dot products).
    #[inline(always)]
    pub fn solve(&self, b: &mut [f64]) {
        let w = self.w;
        let wp = w + 1;
        let n = self.n;
        assert!(b.len() == n && self.ut.len() == n * wp, "solve needs a factorised matrix of order {n}");
        for i in 0..n {
            let j0 = i.saturating_sub(w);
            let row = &self.a[i * wp + (j0 + w - i)..i * wp + w];
            let mut s = b[i];
            for (l, x) in row.iter().zip(&b[j0..i]) {
                s -= l * x;
            }
            b[i] = s * self.ut[i * wp];
        }
        for i in (0..n).rev() {
            let k1 = w.min(n - 1 - i);
            let row = &self.ut[i * wp + 1..i * wp + 1 + k1];
            let mut s = b[i];
            for (l, x) in row.iter().zip(&b[i + 1..i + 1 + k1]) {
                s -= l * x;
            }
            b[i] = s * self.ut[i * wp];
        }
    }
}

/// Four factorised [`Band`] matrices of one order and bandwidth, stored lane by lane side by
/// side (entry k of lane l at `[k][l]`), so that one sweep advances four systems with packed
/// arithmetic. A band solve is a chain of dependent subtractions; four independent chains in
/// the same instructions keep the processor busy where one or two wait on latency. Each lane
/// gets exactly the operations of [`Band::solve`] in the same order, so the same bits.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Band4 {
    n: usize,
    w: usize,
    /// The factors' `a` (L by rows), interleaved.
    l: Vec<[f64; 4]>,
    /// The factors' `ut` (Lᵀ by rows and the inverse diagonal), interleaved.
    u: Vec<[f64; 4]>,
}

impl Band4 {
    /// Four empty lanes of order n and half bandwidth w (set each with [`Band4::set_lane`]).
    pub fn zeros(n: usize, w: usize) -> Self {
        Self { n, w, l: vec![[0.0; 4]; n * (w + 1)], u: vec![[0.0; 4]; n * (w + 1)] }
    }

    /// Copy the factorised matrix `f` into lane `lane`. The slots outside the matrix (row i's
    /// columns before 0, and Lᵀ's columns after n − 1) are set to +0, which the fixed-width
    /// sweeps of [`Band4::solve`] rely on.
    pub fn set_lane(&mut self, lane: usize, f: &Band) {
        let (n, w) = (self.n, self.w);
        let wp = w + 1;
        assert!(
            f.n == n && f.w == w && f.ut.len() == n * wp && lane < 4,
            "Band4 lane {lane} needs a factorised matrix of order {n} and half bandwidth {w}"
        );
        for (d, &v) in self.l.iter_mut().zip(&f.a) {
            d[lane] = v;
        }
        for (d, &v) in self.u.iter_mut().zip(&f.ut) {
            d[lane] = v;
        }
        for i in 0..w.min(n) {
            for k in 0..w - i {
                self.l[i * wp + k][lane] = 0.0;
            }
        }
        for i in n.saturating_sub(w)..n {
            for k in n - i..=w {
                self.u[i * wp + k][lane] = 0.0;
            }
        }
    }

    /// Solve the four systems in place: `x[i][l]` is entry i of lane l's right-hand side, then
    /// of its solution. Each lane gets the operations of [`Band::solve`] in the same order;
    /// for the usual half bandwidths the sweeps run at a fixed width with the last w values
    /// in registers (a value is not stored and reloaded before the next row can use it),
    /// where the terms outside the matrix subtract +0 · +0 (x − (+0) = x exactly).
    #[inline(always)]
    pub fn solve(&self, x: &mut [[f64; 4]]) {
        assert!(
            x.len() == self.n && self.l.len() == self.n * (self.w + 1) && self.u.len() == self.n * (self.w + 1),
            "Band4 solve of order {}",
            self.n
        );
        match self.w {
            1 => self.solve_fixed::<1>(x),
            3 => self.solve_fixed::<3>(x),
            5 => self.solve_fixed::<5>(x),
            7 => self.solve_fixed::<7>(x),
            9 => self.solve_fixed::<9>(x),
            11 => self.solve_fixed::<11>(x),
            _ => self.solve_any(x),
        }
    }

    /// [`Band4::solve`] with the half bandwidth W known at compile time.
    #[inline(always)]
    fn solve_fixed<const W: usize>(&self, x: &mut [[f64; 4]]) {
        let n = x.len();
        let wp = W + 1;
        // Forward: `win` holds x_{i−W} … x_{i−1}, the columns of row i's slots in L.
        let mut win = [[0.0f64; 4]; W];
        for i in 0..n {
            let row = self.l[i * wp..i * wp + W].try_into().expect("band row");
            x[i] = sweep_row(x[i], row, &win, self.u[i * wp]);
            for k in 0..W - 1 {
                win[k] = win[k + 1];
            }
            win[W - 1] = x[i];
        }
        // Backward: `win` holds x_{i+1} … x_{i+W}, the columns of row i's slots in Lᵀ.
        let mut win = [[0.0f64; 4]; W];
        for i in (0..n).rev() {
            let row = self.u[i * wp + 1..i * wp + 1 + W].try_into().expect("band row");
            x[i] = sweep_row(x[i], row, &win, self.u[i * wp]);
            for k in (1..W).rev() {
                win[k] = win[k - 1];
            }
            win[0] = x[i];
        }
    }

    /// [`Band4::solve`] for any half bandwidth (the terms of the matrix only).
    #[inline(always)]
    fn solve_any(&self, x: &mut [[f64; 4]]) {
        let (n, w) = (self.n, self.w);
        let wp = w + 1;
        for i in 0..n {
            let j0 = i.saturating_sub(w);
            let row = &self.l[i * wp + (j0 + w - i)..i * wp + w];
            let mut s = x[i];
            for (l, y) in row.iter().zip(&x[j0..i]) {
                for c in 0..4 {
                    s[c] -= l[c] * y[c];
                }
            }
            let d = self.u[i * wp];
            x[i] = [s[0] * d[0], s[1] * d[1], s[2] * d[2], s[3] * d[3]];
        }
        for i in (0..n).rev() {
            let k1 = w.min(n - 1 - i);
            let row = &self.u[i * wp + 1..i * wp + 1 + k1];
            let mut s = x[i];
            for (l, y) in row.iter().zip(&x[i + 1..i + 1 + k1]) {
                for c in 0..4 {
                    s[c] -= l[c] * y[c];
                }
            }
            let d = self.u[i * wp];
            x[i] = [s[0] * d[0], s[1] * d[1], s[2] * d[2], s[3] * d[3]];
        }
    }
}

/// One row of a four-lane sweep: (b − Σ_k row_k · win_k) · d in every lane, the terms in
/// slot order (the order of [`Band::solve`]).
#[inline(always)]
fn sweep_row<const W: usize>(b: [f64; 4], row: &[[f64; 4]; W], win: &[[f64; 4]; W], d: [f64; 4]) -> [f64; 4] {
    let mut s = b;
    for k in 0..W {
        for c in 0..4 {
            s[c] -= row[k][c] * win[k][c];
        }
    }
    [s[0] * d[0], s[1] * d[1], s[2] * d[2], s[3] * d[3]]
}

/// Stiffness of a Hermite beam element of length h (dofs w1, θ1, w2, θ2).
pub fn beam_stiffness(ei: f64, h: f64) -> [[f64; 4]; 4] {
    let c = ei / (h * h * h);
    [
        [12.0 * c, 6.0 * h * c, -12.0 * c, 6.0 * h * c],
        [6.0 * h * c, 4.0 * h * h * c, -6.0 * h * c, 2.0 * h * h * c],
        [-12.0 * c, -6.0 * h * c, 12.0 * c, -6.0 * h * c],
        [6.0 * h * c, 2.0 * h * h * c, -6.0 * h * c, 4.0 * h * h * c],
    ]
}

/// Consistent mass of a Hermite beam element of length h and mass per length m (dofs w1, θ1,
/// w2, θ2): m h/420 × [156, 22h, 54, −13h; 22h, 4h², 13h, −3h²; 54, 13h, 156, −22h;
/// −13h, −3h², −22h, 4h²] (Przemieniecki, *Theory of Matrix Structural Analysis*, eq. 11.30).
pub fn beam_consistent_mass(m: f64, h: f64) -> [[f64; 4]; 4] {
    let c = m * h / 420.0;
    let h2 = h * h;
    [
        [156.0 * c, 22.0 * h * c, 54.0 * c, -13.0 * h * c],
        [22.0 * h * c, 4.0 * h2 * c, 13.0 * h * c, -3.0 * h2 * c],
        [54.0 * c, 13.0 * h * c, 156.0 * c, -22.0 * h * c],
        [-13.0 * h * c, -3.0 * h2 * c, -22.0 * h * c, 4.0 * h2 * c],
    ]
}

/// Spring points closer than this (m) share a finite-element node, placed at the first of
/// them: the spring then acts at most this far from its nominal position (1 % of the 0.31 m
/// spring spacing).
pub const MERGE_M: f64 = 0.03;

/// One beam body of a section (a slab or the base) for the mesh builder.
struct Body {
    /// Start in section coordinates (m).
    start_m: f64,
    mass_per_length_kg_per_m: f64,
    ei_n_m2: f64,
    /// Points that need a node, from the body's start (m).
    points_m: Vec<f64>,
}

/// The finite-element mesh of one base section with its slabs (all sections are alike).
#[derive(Debug, Clone, PartialEq)]
pub struct SectionMesh {
    /// Degrees of freedom (2 per node).
    pub n: usize,
    /// Half bandwidth of the stiffness matrix.
    pub w: usize,
    /// Beam stiffness (no springs), unfactored.
    pub k_beam: Band,
    /// Lumped mass per dof (kg, kg·m²).
    pub mass: Vec<f64>,
    /// Consistent mass matrix (same band as `k_beam`), unfactored: added to the effective
    /// matrices when a section is refactorised.
    pub m_consistent: Band,
    /// The same as element matrices (dofs w1, θ1, w2, θ2 and the matrix), for the product
    /// M x of every time step: the band is mostly zeros between interleaved bodies.
    pub m_elements: Vec<([usize; 4], [[f64; 4]; 4])>,
    /// Consistent self-weight load per unit gravity (kg·m/s² per m/s²: multiply by g).
    pub weight: Vec<f64>,
    /// Translational dof of each fastener of the section, slab by slab.
    pub fastener_dof: Vec<usize>,
    /// (slab dof, base dof) of each CA spring, slab by slab.
    pub ca_dofs: Vec<(usize, usize)>,
    /// Base dof of each subgrade spring.
    pub sg_dof: Vec<usize>,
    /// Node positions in section coordinates (m) and body (0.. slabs, slabs = the base).
    pub nodes: Vec<(f64, usize)>,
}

impl SectionMesh {
    /// Build the mesh of one section. `subdivide` ≥ 1 splits every element into that many.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        layout: &crate::model::TrackLayout,
        slab_mass_kg_per_m: f64,
        slab_ei_n_m2: f64,
        base_mass_kg_per_m: f64,
        base_ei_n_m2: f64,
        subdivide: usize,
    ) -> Self {
        let spb = layout.slabs_per_base;
        let pitch = if spb > 1 { layout.slab_start_m[1] - layout.slab_start_m[0] } else { layout.slab_length_m };
        let mut bodies = Vec::new();
        for s in 0..spb {
            let mut pts: Vec<f64> = vec![0.0, layout.slab_length_m];
            pts.extend(&layout.fastener_local_m);
            pts.extend(&layout.ca_local_m);
            bodies.push(Body {
                start_m: s as f64 * pitch,
                mass_per_length_kg_per_m: slab_mass_kg_per_m,
                ei_n_m2: slab_ei_n_m2,
                points_m: pts,
            });
        }
        let mut pts: Vec<f64> = vec![0.0, layout.base_length_m];
        pts.extend(&layout.ca_base_local_m);
        pts.extend(&layout.sg_local_m);
        bodies.push(Body {
            start_m: 0.0,
            mass_per_length_kg_per_m: base_mass_kg_per_m,
            ei_n_m2: base_ei_n_m2,
            points_m: pts,
        });
        // Node positions per body: sorted; points closer than `MERGE_M` share one node (the
        // first), so that no element is so short that its stiffness ruins the conditioning
        // (CA and subgrade points of the default base lie 1.5 mm to 3 cm apart); subdivided.
        let tol = MERGE_M;
        let mut body_nodes: Vec<Vec<f64>> = Vec::new();
        for b in &bodies {
            let mut p = b.points_m.clone();
            p.sort_by(f64::total_cmp);
            // dedup_by keeps the first of a run; compare with the kept node, not the neighbour.
            let mut kept: Vec<f64> = Vec::new();
            for x in p {
                if kept.last().is_none_or(|&k| x - k >= tol) {
                    kept.push(x);
                }
            }
            let p = kept;
            let mut q = vec![p[0]];
            for w in p.windows(2) {
                for k in 1..=subdivide {
                    q.push(w[0] + (w[1] - w[0]) * k as f64 / subdivide as f64);
                }
            }
            body_nodes.push(q.into_iter().map(|x| b.start_m + x).collect());
        }
        // Global order: by position, slabs before the base at equal positions.
        let mut nodes: Vec<(f64, usize, usize)> = Vec::new(); // (x, body, local index)
        for (bi, ns) in body_nodes.iter().enumerate() {
            for (k, &x) in ns.iter().enumerate() {
                nodes.push((x, bi, k));
            }
        }
        nodes.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut gidx: Vec<Vec<usize>> = body_nodes.iter().map(|v| vec![0; v.len()]).collect();
        for (g, &(_, bi, k)) in nodes.iter().enumerate() {
            gidx[bi][k] = g;
        }
        let n = 2 * nodes.len();
        let mut w = 1;
        for gi in &gidx {
            for e in gi.windows(2) {
                w = w.max(2 * e[0].abs_diff(e[1]) + 1);
            }
        }
        let mut k_beam = Band::zeros(n, w);
        let mut mass = vec![0.0; n];
        let mut m_consistent = Band::zeros(n, w);
        let mut m_elements = Vec::new();
        let mut weight = vec![0.0; n];
        for (bi, b) in bodies.iter().enumerate() {
            for (e, xs) in gidx[bi].windows(2).zip(body_nodes[bi].windows(2)) {
                let h = xs[1] - xs[0];
                let ke = beam_stiffness(b.ei_n_m2, h);
                let d = [2 * e[0], 2 * e[0] + 1, 2 * e[1], 2 * e[1] + 1];
                for r in 0..4 {
                    for c in 0..=r {
                        k_beam.add(d[r], d[c], ke[r][c]);
                    }
                }
                let m = b.mass_per_length_kg_per_m;
                let me = beam_consistent_mass(m, h);
                for r in 0..4 {
                    for c in 0..=r {
                        m_consistent.add(d[r], d[c], me[r][c]);
                    }
                }
                m_elements.push((d, me));
                for (end, &node) in e.iter().enumerate() {
                    mass[2 * node] += m * h / 2.0;
                    mass[2 * node + 1] += m * h * h * h / 78.0;
                    weight[2 * node] += m * h / 2.0;
                    weight[2 * node + 1] += if end == 0 { m * h * h / 12.0 } else { -m * h * h / 12.0 };
                }
            }
        }
        let find = |bi: usize, x_local: f64| -> usize {
            let x = bodies[bi].start_m + x_local;
            // The node at or just before x (within MERGE_M).
            let k = body_nodes[bi]
                .iter()
                .rposition(|&p| p <= x + 1e-9 && x - p < tol + 1e-9)
                .expect("node at every spring");
            2 * gidx[bi][k]
        };
        let mut fastener_dof = Vec::new();
        let mut ca_dofs = Vec::new();
        for s in 0..spb {
            for &x in &layout.fastener_local_m {
                fastener_dof.push(find(s, x));
            }
            for &x in &layout.ca_local_m {
                ca_dofs.push((find(s, x), find(spb, s as f64 * pitch + x)));
            }
        }
        let sg_dof = layout.sg_local_m.iter().map(|&x| find(spb, x)).collect();
        let nodes = nodes.iter().map(|&(x, b, _)| (x, b)).collect();
        Self { n, w, k_beam, mass, m_consistent, m_elements, weight, fastener_dof, ca_dofs, sg_dof, nodes }
    }

    /// y += M x with the consistent mass matrix, element by element.
    #[inline]
    #[cfg(test)]
    fn consistent_mass_mul_add(&self, x: &[f64], y: &mut [f64]) {
        for (d, me) in &self.m_elements {
            let xe = [x[d[0]], x[d[1]], x[d[2]], x[d[3]]];
            for r in 0..4 {
                y[d[r]] += me[r][0] * xe[0] + me[r][1] * xe[1] + me[r][2] * xe[2] + me[r][3] * xe[3];
            }
        }
    }

    /// y += M x element by element for four vectors side by side (`y[i][l] += (M x_l)_i`
    /// for lanes l = 0..4), in packed arithmetic; each lane gets exactly the operations of a
    /// single product in the same order (the same bits; unit-tested against one).
    #[inline(always)]
    pub fn consistent_mass_mul_add4(&self, x: &[[f64; 4]], y: &mut [[f64; 4]]) {
        for (d, me) in &self.m_elements {
            let e = [x[d[0]], x[d[1]], x[d[2]], x[d[3]]];
            for r in 0..4 {
                let yr = &mut y[d[r]];
                for l in 0..4 {
                    yr[l] += me[r][0] * e[0][l] + me[r][1] * e[1][l] + me[r][2] * e[2][l] + me[r][3] * e[3][l];
                }
            }
        }
    }
}

/// Static response of one section with a given set of springs: the factorised stiffness, the
/// displacements under a unit load at each fastener (columns) and the fastener compliance.
#[derive(Debug, Clone, PartialEq)]
pub struct SectionStatic {
    /// Stiffness (beams + active springs).
    pub k: Band,
    /// Its factorisation.
    pub factor: Band,
    /// Column j (length n): displacements under a unit downward load at fastener j.
    pub cols: Vec<f64>,
    /// Compliance at the fasteners, row-major (per × per, m/N).
    pub g: Vec<f64>,
}

impl SectionStatic {
    /// From a factorised stiffness and the fastener dofs.
    pub fn new(k: Band, fastener_dof: &[usize]) -> Result<Self, usize> {
        let mut factor = k.clone();
        factor.factor()?;
        let n = factor.n;
        let mut work = Vec::new();
        let per = fastener_dof.len();
        let mut cols = vec![0.0; per * n];
        let mut g = vec![0.0; per * per];
        for (j, &d) in fastener_dof.iter().enumerate() {
            let c = &mut cols[j * n..(j + 1) * n];
            c[d] = 1.0;
            factor.solve_refined(&k, c, &mut work);
            for (i, &di) in fastener_dof.iter().enumerate() {
                g[i * per + j] = c[di];
            }
        }
        Ok(Self { k, factor, cols, g })
    }
}

/// The finite-element part of a model: the section mesh, the rail's static compliance at the
/// fasteners, and caches shared by every run.
#[derive(Debug, Clone)]
pub struct FeData {
    /// Mesh of one base section with its slabs.
    pub mesh: SectionMesh,
    /// H_r = Y Ω⁻² Yᵀ: static rail displacement at fastener i under a unit load at fastener j
    /// (rail alone, simply supported, retained modes), row-major (m/N).
    pub hr: Vec<f64>,
    /// Cholesky factor of H_r + I/k_p (the rail on its fasteners over rigid slabs).
    pub rail_on_rigid_supports: nalgebra::Cholesky<f64, nalgebra::Dyn>,
    /// Static response of a section with every spring in contact (built on first use).
    pub all_active: std::sync::OnceLock<SectionStatic>,
    /// (ω, Δt limit) of the explicit part (built on first use).
    pub limit: std::sync::OnceLock<(f64, f64)>,
}

impl FeData {
    /// From the mesh and the rail tables (`rail_fast`: fastener × mode, row-major).
    pub fn new(mesh: SectionMesh, rail_fast: &[f64], n_fasteners: usize, rail_omega2: &[f64], kp: f64) -> Self {
        let nm = rail_omega2.len();
        let nf = n_fasteners;
        let mut scaled = vec![0.0; nf * nm];
        for i in 0..nf {
            for k in 0..nm {
                scaled[i * nm + k] = rail_fast[i * nm + k] / rail_omega2[k];
            }
        }
        let mut hr = vec![0.0; nf * nf];
        for i in 0..nf {
            for j in 0..=i {
                let a = &scaled[i * nm..(i + 1) * nm];
                let b = &rail_fast[j * nm..(j + 1) * nm];
                let v: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
                hr[i * nf + j] = v;
                hr[j * nf + i] = v;
            }
        }
        let mut a = nalgebra::DMatrix::from_row_slice(nf, nf, &hr);
        for i in 0..nf {
            a[(i, i)] += 1.0 / kp;
        }
        let rail_on_rigid_supports = a.cholesky().expect("H_r + I/k_p is positive definite");
        Self {
            mesh,
            hr,
            rail_on_rigid_supports,
            all_active: std::sync::OnceLock::new(),
            limit: std::sync::OnceLock::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{TrackLayout, TrackParams};

    #[test]
    fn band_cholesky_solves_a_random_spd_band() {
        let (n, w) = (40, 5);
        let mut a = Band::zeros(n, w);
        let mut dense = vec![vec![0.0; n]; n];
        let mut seed = 1u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for i in 0..n {
            for j in i.saturating_sub(w)..i {
                let v = rnd();
                a.add(i, j, v);
                dense[i][j] = v;
                dense[j][i] = v;
            }
            a.add(i, i, 4.0);
            dense[i][i] = 4.0;
        }
        let x: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let mut b = vec![0.0; n];
        a.mul_add(&x, &mut b);
        for i in 0..n {
            let want: f64 = (0..n).map(|j| dense[i][j] * x[j]).sum();
            assert!((b[i] - want).abs() < 1e-12);
        }
        a.factor().unwrap();
        a.solve(&mut b);
        for i in 0..n {
            assert!((b[i] - x[i]).abs() < 1e-12, "{i}: {} vs {}", b[i], x[i]);
        }
    }

    /// A refactorisation from the first changed row gives the bits of a full factorisation
    /// of the changed matrix (factor and transposed rows), wherever the change starts.
    #[test]
    fn refactor_from_the_first_changed_row_is_a_full_factorisation() {
        let (n, w) = (40, 6);
        let mut seed = 5u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut a = Band::zeros(n, w);
        for i in 0..n {
            for j in i.saturating_sub(w)..i {
                a.add(i, j, rnd());
            }
            a.add(i, i, 4.0 + rnd());
        }
        for r0 in [0, 1, 7, 33, 39, 40] {
            let mut f = a.clone();
            f.factor().unwrap();
            let mut changed = a.clone();
            if r0 < n {
                // A spring between dofs r0 and r0 + 3 (or the last dof), as a contact switch adds.
                let d = (r0 + 3).min(n - 1);
                changed.add(r0, r0, 2.0);
                changed.add(d, d, 2.0);
                if d != r0 {
                    changed.add(d, r0, -2.0);
                }
            }
            let mut full = changed.clone();
            full.factor().unwrap();
            f.refactor_from(r0, &changed).unwrap();
            assert!(f.a.iter().zip(&full.a).all(|(p, q)| p.to_bits() == q.to_bits()), "factor from row {r0}");
            assert!(f.ut.iter().zip(&full.ut).all(|(p, q)| p.to_bits() == q.to_bits()), "transposed rows from {r0}");
            assert_eq!(f.ut.len(), full.ut.len());
        }
    }

    /// Four systems solved in one [`Band4`] give the bits of four single solves, whatever the
    /// lane each matrix sits in, after a lane is replaced, for fixed-width and general half
    /// bandwidths (one wider than the order), and whatever the source holds outside the band.
    #[test]
    fn four_lane_solve_is_bit_identical_to_four_solves() {
        for (n, w) in [(41, 7), (30, 5), (23, 4), (9, 11)] {
            let mut seed = 11u64 + n as u64;
            let mut rnd = || {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            };
            let mut m: Vec<Band> = (0..5).map(|_| Band::zeros(n, w)).collect();
            for k in &mut m {
                for i in 0..n {
                    for j in i.saturating_sub(w)..i {
                        k.add(i, j, rnd());
                    }
                    k.add(i, i, 4.0 + rnd());
                }
                k.factor().unwrap();
            }
            let b: Vec<Vec<f64>> = (0..5).map(|l| (0..n).map(|_| 10f64.powi(l) * rnd()).collect()).collect();
            let single = |k: &Band, r: &[f64]| {
                let mut x = r.to_vec();
                k.solve(&mut x);
                x
            };
            let mut q = Band4::zeros(n, w);
            for (lane, k) in [3, 0, 2, 1].into_iter().enumerate() {
                q.set_lane(lane, &m[k]);
            }
            let check = |q: &Band4, order: [usize; 4]| {
                let mut x: Vec<[f64; 4]> = (0..n).map(|i| order.map(|k| b[k][i])).collect();
                q.solve(&mut x);
                for (lane, &k) in order.iter().enumerate() {
                    let want = single(&m[k], &b[k]);
                    assert!((0..n).all(|i| x[i][lane].to_bits() == want[i].to_bits()), "n {n}, w {w}, lane {lane}");
                }
            };
            check(&q, [3, 0, 2, 1]);
            // Garbage outside the band of the source must not reach the solution.
            let mut g = m[4].clone();
            let wp = w + 1;
            for i in 0..w.min(n) {
                for k in 0..w - i {
                    g.a[i * wp + k] = f64::NAN;
                }
            }
            for i in n.saturating_sub(w)..n {
                for k in n - i..=w {
                    g.ut[i * wp + k] = f64::INFINITY;
                }
            }
            q.set_lane(2, &g);
            check(&q, [3, 0, 4, 1]);
        }
    }

    /// A cantilever-free check of the element: a simply supported span of 4 elements under a
    /// central point load has the closed-form midspan deflection P L³ / (48 EI).
    #[test]
    fn hermite_beam_is_exact_for_a_point_load() {
        let (ei, l, p) = (2.0e7, 5.0, 1.0e4);
        let ne = 4;
        let h = l / ne as f64;
        let n = 2 * (ne + 1);
        let mut k = Band::zeros(n, 3);
        for e in 0..ne {
            let ke = beam_stiffness(ei, h);
            let d = [2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3];
            for r in 0..4 {
                for c in 0..=r {
                    k.add(d[r], d[c], ke[r][c]);
                }
            }
        }
        // Supports: penalty springs on w at both ends.
        k.add(0, 0, 1e16);
        k.add(n - 2, n - 2, 1e16);
        k.factor().unwrap();
        let mut f = vec![0.0; n];
        f[2 * (ne / 2)] = p;
        k.solve(&mut f);
        let want = p * l.powi(3) / (48.0 * ei);
        assert!((f[2 * (ne / 2)] - want).abs() < 1e-9 * want, "{} vs {want}", f[2 * (ne / 2)]);
    }

    /// Lowest flexural frequency of a free–free beam from the element matrices: the consistent
    /// mass is a Rayleigh–Ritz discretisation, so it lies above the closed form
    /// ω₁ = (4.730041)² √(EI / (m L⁴)) (Timoshenko, *Vibration Problems in Engineering*, free–free
    /// beam, β₁L = 4.730041) and converges to it at the rate of the theory; the lumped (HRZ)
    /// mass lies below.
    #[test]
    fn consistent_mass_gives_the_free_free_frequency_from_above() {
        let (ei, m, l): (f64, f64, f64) = (2.47e7, 570.0, 4.96);
        let exact = 4.730041f64.powi(2) * (ei / (m * l.powi(4))).sqrt();
        let omega1 = |ne: usize, consistent: bool| -> f64 {
            let h = l / ne as f64;
            let n = 2 * (ne + 1);
            let mut kd = nalgebra::DMatrix::<f64>::zeros(n, n);
            let mut md = nalgebra::DMatrix::<f64>::zeros(n, n);
            for e in 0..ne {
                let ke = beam_stiffness(ei, h);
                let me = beam_consistent_mass(m, h);
                for r in 0..4 {
                    for c in 0..4 {
                        kd[(2 * e + r, 2 * e + c)] += ke[r][c];
                        if consistent {
                            md[(2 * e + r, 2 * e + c)] += me[r][c];
                        }
                    }
                }
                if !consistent {
                    for node in [e, e + 1] {
                        md[(2 * node, 2 * node)] += m * h / 2.0;
                        md[(2 * node + 1, 2 * node + 1)] += m * h * h * h / 78.0;
                    }
                }
            }
            let lm = md.cholesky().unwrap().l();
            let li = lm.clone().try_inverse().unwrap();
            let a = &li * kd * li.transpose();
            let mut ev: Vec<f64> = a.symmetric_eigenvalues().iter().cloned().collect();
            ev.sort_by(f64::total_cmp);
            // Two rigid-body modes (≈ 0), then the first flexural mode.
            assert!(ev[1].abs() < 1e-6 * ev[2], "rigid modes {ev:?}");
            ev[2].sqrt()
        };
        for ne in [2, 4, 8] {
            let c = omega1(ne, true);
            assert!(c > exact * (1.0 - 1e-9), "{ne} elements: {c} below the exact {exact}");
        }
        // Cubic Hermite elements with their consistent mass converge in the eigenvalues as h⁴
        // (Strang & Fix, *An Analysis of the Finite Element Method*, §6.3), the frequency too:
        // halving the elements must cut the error at least 8-fold (order ≥ 3 asymptotically).
        let (e4, e8) = (omega1(4, true) - exact, omega1(8, true) - exact);
        assert!(e4 > 8.0 * e8, "error 4 elements {e4}, 8 elements {e8}: below third order");
        assert!(omega1(8, false) < exact, "lumped mass should lie below the exact frequency");
        // Total translational mass: 1ᵀ M 1 over the w dofs = m L.
        let me = beam_consistent_mass(m, l);
        let tm = me[0][0] + me[0][2] + me[2][0] + me[2][2];
        assert!((tm - m * l).abs() < 1e-9 * m * l);
    }

    /// The element-by-element product M x equals the assembled band's.
    #[test]
    fn consistent_mass_product_matches_the_band() {
        let t = TrackParams::default();
        let l = TrackLayout::new(&t).unwrap();
        let m = SectionMesh::new(&l, 570.0, 2.47e7, 1125.0, 1.1e8, 2);
        let x: Vec<f64> = (0..m.n).map(|i| ((i * 37 % 101) as f64 - 50.0) * 1e-3).collect();
        let (mut a, mut b) = (vec![0.0; m.n], vec![0.0; m.n]);
        m.m_consistent.mul_add(&x, &mut a);
        m.consistent_mass_mul_add(&x, &mut b);
        let scale = a.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        for i in 0..m.n {
            assert!((a[i] - b[i]).abs() <= 1e-12 * scale, "{i}: {} vs {}", a[i], b[i]);
        }
        // Four products side by side: the bits of each single product.
        let xs: Vec<Vec<f64>> =
            (0..4).map(|l| x.iter().map(|v| (l as f64 + 1.0) * v + 1e-4 * l as f64).collect()).collect();
        let mut y4 = vec![[1.0, 0.0, -2.0, 0.5]; m.n];
        let x4: Vec<[f64; 4]> = (0..m.n).map(|i| [xs[0][i], xs[1][i], xs[2][i], xs[3][i]]).collect();
        m.consistent_mass_mul_add4(&x4, &mut y4);
        for (l, y0) in [1.0, 0.0, -2.0, 0.5].into_iter().enumerate() {
            let mut want = vec![y0; m.n];
            m.consistent_mass_mul_add(&xs[l], &mut want);
            assert!((0..m.n).all(|i| y4[i][l].to_bits() == want[i].to_bits()), "lane {l}");
        }
    }

    #[test]
    fn default_section_mesh() {
        let t = TrackParams::default();
        let l = TrackLayout::new(&t).unwrap();
        let m = SectionMesh::new(&l, 570.0, 2.47e7, 1125.0, 1.1e8, 1);
        assert_eq!(m.fastener_dof.len(), 24);
        assert_eq!(m.ca_dofs.len(), 48);
        assert_eq!(m.sg_dof.len(), 48);
        // Mass and weight add up to the bodies' masses.
        let tm: f64 = (0..m.n).step_by(2).map(|i| m.mass[i]).sum();
        let want = 3.0 * 570.0 * l.slab_length_m + 1125.0 * l.base_length_m;
        assert!((tm - want).abs() < 1e-9 * want);
        let tw: f64 = (0..m.n).step_by(2).map(|i| m.weight[i]).sum();
        assert!((tw - want).abs() < 1e-9 * want);
        assert!(m.w <= 12, "bandwidth {}", m.w);
    }
}
