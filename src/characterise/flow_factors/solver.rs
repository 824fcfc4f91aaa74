//! The local Reynolds cell problems on the rough gap and their solver.
//!
//! Finite volumes on the scan grid (one cell per height sample), 5-point stencil, face conductance the
//! harmonic mean of the two cells' g³ (g = h_T/h, zero where either cell is in contact), solved by
//! preconditioned conjugate gradients. The preconditioner is one symmetric V-cycle of an aggregation
//! multigrid: 2×2 piecewise-constant aggregates, coarse couplings = ½ × the Galerkin sum of the fine
//! couplings crossing between aggregates (the ½ makes the coarse operator equal to the rediscretised one on a
//! uniform gap, the usual over-correction of unsmoothed aggregation), forward Gauss–Seidel before and
//! backward Gauss–Seidel after the coarse correction (so the preconditioner is symmetric), dense Cholesky on
//! the coarsest grid. Aggregating conductances keeps the zero-conductance (contact) structure on every grid,
//! which is what keeps the iteration count bounded near percolation where geometric rediscretisation fails.

/// Driving direction of a cell problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Dir {
    /// Along columns (sliding direction).
    X,
    /// Along rows.
    Y,
}

/// Which cell problem: unit mean pressure gradient, or sliding (Couette) source.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    /// −∇·(g³∇w) = ∂(g³)/∂x-type corrector of p = −x + w (Bayada–Chambat cell problem).
    Pressure,
    /// −∇·(g³∇π) = ∂g/∂x (Patir–Cheng 1979 shear flow problem, rough-surface frame).
    Shear,
}

/// The gap geometry of one separation level: conductances and face gaps in both directions.
pub(crate) struct Gap {
    pub nx: usize,
    pub ny: usize,
    pub dx: f64,
    pub dy: f64,
    pub periodic: bool,
    /// cell gap g = h_T/h_nom
    pub g: Vec<f64>,
    /// cell conductance g³
    pub k: Vec<f64>,
    /// conductance of the face east of each cell (to column j+1, wrapping if periodic; 0 on the last
    /// column otherwise)
    pub kx: Vec<f64>,
    /// conductance of the face north of each cell (to row i+1)
    pub ky: Vec<f64>,
    /// gap on the east face, g_f = (g³_f)^{1/3} (the gap consistent with the harmonic conductance: a face
    /// next to a nearly closed cell carries a Couette flux limited by that cell, and 0 when blocked, else
    /// mass would vanish into the contact)
    pub gx: Vec<f64>,
    /// gap on the north face
    pub gy: Vec<f64>,
}

impl Gap {
    /// Build from the cell gaps g (row-major (ny, nx), ≥ 0).
    pub fn new(g: Vec<f64>, nx: usize, ny: usize, dx: f64, dy: f64, periodic: bool) -> Self {
        let n = nx * ny;
        let k: Vec<f64> = g.iter().map(|&v| v * v * v).collect();
        let mut kx = vec![0.0; n];
        let mut ky = vec![0.0; n];
        let mut gx = vec![0.0; n];
        let mut gy = vec![0.0; n];
        let harm = |a: f64, b: f64| {
            if a > 0.0 && b > 0.0 {
                2.0 * a * b / (a + b)
            } else {
                0.0
            }
        };
        for i in 0..ny {
            for j in 0..nx {
                let c = i * nx + j;
                if j + 1 < nx || periodic {
                    let e = i * nx + (j + 1) % nx;
                    kx[c] = harm(k[c], k[e]);
                    gx[c] = kx[c].cbrt();
                }
                if i + 1 < ny || periodic {
                    let nn = ((i + 1) % ny) * nx + j;
                    ky[c] = harm(k[c], k[nn]);
                    gy[c] = ky[c].cbrt();
                }
            }
        }
        Self {
            nx,
            ny,
            dx,
            dy,
            periodic,
            g,
            k,
            kx,
            ky,
            gx,
            gy,
        }
    }

    /// Connected wetted components (4-neighbour, through open faces); `usize::MAX` for contact cells.
    pub fn components(&self) -> (Vec<usize>, usize) {
        let (nx, ny) = (self.nx, self.ny);
        let n = nx * ny;
        let mut label = vec![usize::MAX; n];
        let mut stack = Vec::new();
        let mut count = 0;
        for s in 0..n {
            if label[s] != usize::MAX || self.k[s] <= 0.0 {
                continue;
            }
            label[s] = count;
            stack.push(s);
            while let Some(c) = stack.pop() {
                let (w, e, so, no) = periodic_neighbours(c, nx, ny);
                for (nb, open) in [(e, self.kx[c]), (w, self.kx[w]), (no, self.ky[c]), (so, self.ky[so])] {
                    if open > 0.0 && label[nb] == usize::MAX {
                        label[nb] = count;
                        stack.push(nb);
                    }
                }
            }
            count += 1;
        }
        (label, count)
    }

    /// Whether some wetted cluster carries mean flow along `dir`: with mirror cells, a cluster touching
    /// both boundaries normal to `dir`; with periodic cells, a cluster that winds around the period along
    /// `dir` (found as a cell reached with two different unwrapped offsets).
    pub fn spans(&self, dir: Dir) -> bool {
        let (nx, ny) = (self.nx, self.ny);
        let n = nx * ny;
        if self.periodic {
            let mut off = vec![i64::MIN; n];
            let mut stack = Vec::new();
            for s in 0..n {
                if off[s] != i64::MIN || self.k[s] <= 0.0 {
                    continue;
                }
                off[s] = 0;
                stack.push(s);
                while let Some(c) = stack.pop() {
                    let (i, j) = (c / nx, c % nx);
                    let (w, e, so, no) = periodic_neighbours(c, nx, ny);
                    let o = off[c];
                    let (de, dw, dn, ds) = match dir {
                        Dir::X => ((j + 1 == nx) as i64, -((j == 0) as i64), 0, 0),
                        Dir::Y => (0, 0, (i + 1 == ny) as i64, -((i == 0) as i64)),
                    };
                    for (nb, open, d) in [
                        (e, self.kx[c], de),
                        (w, self.kx[w], dw),
                        (no, self.ky[c], dn),
                        (so, self.ky[so], ds),
                    ] {
                        if open > 0.0 {
                            if off[nb] == i64::MIN {
                                off[nb] = o + d;
                                stack.push(nb);
                            } else if off[nb] != o + d {
                                return true;
                            }
                        }
                    }
                }
            }
            return false;
        }
        let (label, count) = self.components();
        let mut lo = vec![false; count];
        let first_last = |t: usize| -> (usize, usize) {
            match dir {
                Dir::X => (t * nx, t * nx + nx - 1),
                Dir::Y => (t, (ny - 1) * nx + t),
            }
        };
        let m = if dir == Dir::X { ny } else { nx };
        for t in 0..m {
            let (a, _) = first_last(t);
            if label[a] != usize::MAX {
                lo[label[a]] = true;
            }
        }
        for t in 0..m {
            let (_, b) = first_last(t);
            if label[b] != usize::MAX && lo[label[b]] {
                return true;
            }
        }
        false
    }
}

/// One grid of the multigrid hierarchy: a symmetric 5-point operator with couplings to the east and north
/// neighbours (wrapping; zero couplings where there is no face) and a diagonal leak (Dirichlet faces and
/// pinned neighbours). Row c: diag_c u_c − Σ a_cn u_n.
struct Grid {
    nx: usize,
    ny: usize,
    ax: Vec<f64>,
    ay: Vec<f64>,
    leak: Vec<f64>,
    inv_diag: Vec<f64>,
    diag: Vec<f64>,
    // workspace
    b: Vec<f64>,
    x: Vec<f64>,
    r: Vec<f64>,
    /// K-cycle workspace (coarse grids only): the level's right-hand side, the two preconditioned
    /// directions and their images under A
    kb: Vec<f64>,
    c1: Vec<f64>,
    v1: Vec<f64>,
    v2: Vec<f64>,
}

impl Grid {
    fn new(nx: usize, ny: usize, ax: Vec<f64>, ay: Vec<f64>, leak: Vec<f64>) -> Self {
        let n = nx * ny;
        let mut diag = vec![0.0; n];
        for i in 0..ny {
            for j in 0..nx {
                let c = i * nx + j;
                let w = i * nx + (j + nx - 1) % nx;
                let s = ((i + ny - 1) % ny) * nx + j;
                diag[c] = ax[c] + ax[w] + ay[c] + ay[s] + leak[c];
            }
        }
        let inv_diag = diag.iter().map(|&d| if d > 0.0 { 1.0 / d } else { 0.0 }).collect();
        Self {
            nx,
            ny,
            ax,
            ay,
            leak,
            inv_diag,
            diag,
            b: vec![0.0; n],
            x: vec![0.0; n],
            r: vec![0.0; n],
            kb: Vec::new(),
            c1: Vec::new(),
            v1: Vec::new(),
            v2: Vec::new(),
        }
    }

    fn alloc_krylov(&mut self) {
        let n = self.nx * self.ny;
        self.kb = vec![0.0; n];
        self.c1 = vec![0.0; n];
        self.v1 = vec![0.0; n];
        self.v2 = vec![0.0; n];
    }

    /// y = A u.
    fn apply(&self, u: &[f64], y: &mut [f64]) {
        let (nx, ny) = (self.nx, self.ny);
        for i in 0..ny {
            let rn = ((i + 1) % ny) * nx;
            let rs = ((i + ny - 1) % ny) * nx;
            let r0 = i * nx;
            for j in 0..nx {
                let c = r0 + j;
                if self.inv_diag[c] == 0.0 {
                    y[c] = 0.0;
                    continue;
                }
                let je = if j + 1 < nx { j + 1 } else { 0 };
                let jw = if j > 0 { j - 1 } else { nx - 1 };
                y[c] = self.diag[c] * u[c]
                    - self.ax[c] * u[r0 + je]
                    - self.ax[r0 + jw] * u[r0 + jw]
                    - self.ay[c] * u[rn + j]
                    - self.ay[rs + j] * u[rs + j];
            }
        }
    }

    #[inline]
    fn relax(&mut self, c: usize, i: usize, j: usize) {
        let (nx, ny) = (self.nx, self.ny);
        let id = self.inv_diag[c];
        if id == 0.0 {
            return;
        }
        let r0 = i * nx;
        let rn = ((i + 1) % ny) * nx;
        let rs = ((i + ny - 1) % ny) * nx;
        let je = if j + 1 < nx { j + 1 } else { 0 };
        let jw = if j > 0 { j - 1 } else { nx - 1 };
        let x = &self.x;
        let s = self.b[c]
            + self.ax[c] * x[r0 + je]
            + self.ax[r0 + jw] * x[r0 + jw]
            + self.ay[c] * x[rn + j]
            + self.ay[rs + j] * x[rs + j];
        self.x[c] = s * id;
    }

    fn gs_forward(&mut self) {
        for i in 0..self.ny {
            for j in 0..self.nx {
                self.relax(i * self.nx + j, i, j);
            }
        }
    }

    fn gs_backward(&mut self) {
        for i in (0..self.ny).rev() {
            for j in (0..self.nx).rev() {
                self.relax(i * self.nx + j, i, j);
            }
        }
    }

    /// r = b − A x.
    fn residual(&mut self) {
        let mut r = std::mem::take(&mut self.r);
        self.apply(&self.x, &mut r);
        for (rv, bv) in r.iter_mut().zip(&self.b) {
            *rv = bv - *rv;
        }
        self.r = r;
    }

    /// The coarse grid: 2×2 aggregates, ½ × Galerkin couplings.
    fn coarsen(&self, scale: f64) -> Grid {
        let (nx, ny) = (self.nx, self.ny);
        let (ncx, ncy) = (nx.div_ceil(2), ny.div_ceil(2));
        let nc = ncx * ncy;
        let mut ax = vec![0.0; nc];
        let mut ay = vec![0.0; nc];
        let mut leak = vec![0.0; nc];
        for i in 0..ny {
            for j in 0..nx {
                let c = i * nx + j;
                let (ci, cj) = (i / 2, j / 2);
                let cc = ci * ncx + cj;
                leak[cc] += scale * self.leak[c];
                if self.ax[c] > 0.0 {
                    let je = (j + 1) % nx;
                    let cje = je / 2;
                    if cje != cj {
                        // crossing face: east of aggregate cj (wrapping from the last aggregate)
                        debug_assert!(cje == (cj + 1) % ncx);
                        ax[cc] += scale * self.ax[c];
                    }
                }
                if self.ay[c] > 0.0 {
                    let inn = (i + 1) % ny;
                    let cin = inn / 2;
                    if cin != ci {
                        ay[cc] += scale * self.ay[c];
                    }
                }
            }
        }
        Grid::new(ncx, ncy, ax, ay, leak)
    }
}

/// Dense Cholesky factor of the coarsest grid (inactive rows replaced by identity).
struct Dense {
    n: usize,
    l: Vec<f64>,
}

impl Dense {
    fn new(g: &Grid) -> Self {
        let n = g.nx * g.ny;
        let mut a = vec![0.0; n * n];
        let (nx, ny) = (g.nx, g.ny);
        for i in 0..ny {
            for j in 0..nx {
                let c = i * nx + j;
                if g.inv_diag[c] == 0.0 {
                    a[c * n + c] = 1.0;
                    continue;
                }
                a[c * n + c] += g.diag[c];
                let e = i * nx + (j + 1) % nx;
                let no = ((i + 1) % ny) * nx + j;
                for (nb, v) in [(e, g.ax[c]), (no, g.ay[c])] {
                    if v != 0.0 {
                        a[c * n + nb] -= v;
                        a[nb * n + c] -= v;
                    }
                }
            }
        }
        // a relative diagonal shift keeps the coarse factor safely positive definite when an aggregated
        // component hangs on a tiny leak (rounding could otherwise make a pivot ≤ 0 and the preconditioner
        // indefinite, which stalls PCG); it only changes the preconditioner, never the PCG answer
        let dmax = g.diag.iter().copied().fold(0.0, f64::max);
        for c in 0..n {
            a[c * n + c] += 1e-8 * dmax;
        }
        for k in 0..n {
            let mut d = a[k * n + k];
            for m in 0..k {
                d -= a[k * n + m] * a[k * n + m];
            }
            let d = d.max(1e-300).sqrt();
            a[k * n + k] = d;
            for r in (k + 1)..n {
                let mut s = a[r * n + k];
                for m in 0..k {
                    s -= a[r * n + m] * a[k * n + m];
                }
                a[r * n + k] = s / d;
            }
        }
        Self { n, l: a }
    }

    fn solve(&self, b: &[f64], x: &mut [f64]) {
        let n = self.n;
        for r in 0..n {
            let mut s = b[r];
            for m in 0..r {
                s -= self.l[r * n + m] * x[m];
            }
            x[r] = s / self.l[r * n + r];
        }
        for r in (0..n).rev() {
            let mut s = x[r];
            for m in (r + 1)..n {
                s -= self.l[m * n + r] * x[m];
            }
            x[r] = s / self.l[r * n + r];
        }
    }
}

/// An assembled cell problem with its multigrid preconditioner.
pub(crate) struct CellProblem {
    grids: Vec<Grid>,
    coarse: Dense,
    /// label of each cell's component (usize::MAX for contact)
    label: Vec<usize>,
    /// pinned cell per component (usize::MAX when the component touches a Dirichlet boundary)
    pin: Vec<usize>,
}

/// Coarsest grid size (unknowns) solved densely.
const COARSE_MAX: usize = 256;

fn kcycle() -> bool {
    std::env::var("TOPO_FF_K").map(|v| v != "0").unwrap_or(true)
}

fn trace() -> bool {
    std::env::var("TOPO_FF_TRACE").is_ok()
}

fn coarse_scale() -> f64 {
    std::env::var("TOPO_FF_SCALE").ok().and_then(|v| v.parse().ok()).unwrap_or(0.5)
}

impl CellProblem {
    /// Operator for problems driven along `dir`. Periodic: periodic in both directions, every component
    /// pinned at one cell (the corrector is defined up to a constant per component). Mirror: Dirichlet
    /// u = 0 on the two faces normal to `dir` (half-cell distance, the mirror image's face), no flux on the
    /// other two; only components not reaching a Dirichlet face are pinned.
    pub fn new(gap: &Gap, dir: Dir) -> Self {
        let (nx, ny) = (gap.nx, gap.ny);
        let n = nx * ny;
        let cx = gap.dy / gap.dx;
        let cy = gap.dx / gap.dy;
        let mut ax: Vec<f64> = gap.kx.iter().map(|k| cx * k).collect();
        let mut ay: Vec<f64> = gap.ky.iter().map(|k| cy * k).collect();
        let mut leak = vec![0.0; n];
        if !gap.periodic {
            match dir {
                Dir::X => {
                    for i in 0..ny {
                        for j in [0, nx - 1] {
                            let c = i * nx + j;
                            leak[c] += 2.0 * cx * gap.k[c];
                        }
                    }
                }
                Dir::Y => {
                    for j in 0..nx {
                        for i in [0, ny - 1] {
                            let c = i * nx + j;
                            leak[c] += 2.0 * cy * gap.k[c];
                        }
                    }
                }
            }
        }
        let (label, count) = gap.components();
        let mut anchored = vec![false; count];
        for c in 0..n {
            if label[c] != usize::MAX && leak[c] > 0.0 {
                anchored[label[c]] = true;
            }
        }
        let mut pin = vec![usize::MAX; count];
        for c in 0..n {
            let l = label[c];
            if l != usize::MAX && !anchored[l] && pin[l] == usize::MAX {
                pin[l] = c;
                // pinned: u_c = 0; its couplings become leaks on the neighbours
                let (w, e, so, no) = periodic_neighbours(c, nx, ny);
                leak[e] += ax[c];
                ax[c] = 0.0;
                leak[w] += ax[w];
                ax[w] = 0.0;
                leak[no] += ay[c];
                ay[c] = 0.0;
                leak[so] += ay[so];
                ay[so] = 0.0;
                leak[c] = 0.0;
            }
        }
        let mut grids = vec![Grid::new(nx, ny, ax, ay, leak)];
        loop {
            let last = grids.last().expect("at least the fine grid");
            if last.nx * last.ny <= COARSE_MAX || (last.nx == 1 && last.ny == 1) {
                break;
            }
            let c = last.coarsen(coarse_scale());
            grids.push(c);
        }
        let nl = grids.len();
        if kcycle() {
            // levels 1 … nl−2 are solved by two flexible-CG steps (the coarsest one exactly)
            for g in grids.iter_mut().take(nl.saturating_sub(1)).skip(1) {
                g.alloc_krylov();
            }
        }
        let coarse = Dense::new(grids.last().expect("non-empty"));
        Self {
            grids,
            coarse,
            label,
            pin,
        }
    }

    /// Whether the cell is an unknown (wetted and not pinned).
    pub fn active(&self, c: usize) -> bool {
        self.grids[0].inv_diag[c] != 0.0
    }

    /// Shift a warm-start guess so that every pinned cell holds 0 (removing the per-component constant the
    /// previous level's pinning left), and zero it on inactive cells.
    pub fn prepare_guess(&self, x: &mut [f64]) {
        let mut shift = vec![0.0; self.pin.len()];
        for (l, &p) in self.pin.iter().enumerate() {
            if p != usize::MAX {
                shift[l] = x[p];
            }
        }
        for (c, v) in x.iter_mut().enumerate() {
            let l = self.label[c];
            if l == usize::MAX || !self.active(c) {
                *v = 0.0;
            } else {
                *v -= shift[l];
            }
        }
    }

    /// z = M⁻¹ r: one multigrid cycle (V, or K with `kcycle()`).
    fn precondition(&mut self, r: &[f64], z: &mut [f64]) {
        self.grids[0].b.copy_from_slice(r);
        self.cycle(0);
        z.copy_from_slice(&self.grids[0].x);
    }

    /// One cycle on level `l`: grids[l].x ≈ A_l⁻¹ grids[l].b (overwrites grids[l].b only when l > 0 and the
    /// K-cycle uses it for its second direction).
    fn cycle(&mut self, l: usize) {
        let nl = self.grids.len();
        if l == nl - 1 {
            let g = &mut self.grids[l];
            for (c, v) in g.b.iter_mut().enumerate() {
                if g.inv_diag[c] == 0.0 {
                    *v = 0.0;
                }
            }
            let mut x = std::mem::take(&mut g.x);
            self.coarse.solve(&g.b, &mut x);
            g.x = x;
            return;
        }
        {
            let (fine, rest) = self.grids.split_at_mut(l + 1);
            let f = &mut fine[l];
            let c = &mut rest[0];
            f.x.iter_mut().for_each(|v| *v = 0.0);
            f.gs_forward();
            f.residual();
            c.b.iter_mut().for_each(|v| *v = 0.0);
            let ncx = c.nx;
            for i in 0..f.ny {
                for j in 0..f.nx {
                    c.b[(i / 2) * ncx + j / 2] += f.r[i * f.nx + j];
                }
            }
        }
        if l + 1 < nl - 1 && !self.grids[l + 1].kb.is_empty() {
            self.kstep(l + 1);
        } else {
            self.cycle(l + 1);
        }
        let (fine, rest) = self.grids.split_at_mut(l + 1);
        let f = &mut fine[l];
        let c = &rest[0];
        let ncx = c.nx;
        for i in 0..f.ny {
            for j in 0..f.nx {
                let idx = i * f.nx + j;
                if f.inv_diag[idx] != 0.0 {
                    f.x[idx] += c.x[(i / 2) * ncx + j / 2];
                }
            }
        }
        f.gs_backward();
    }

    /// K-cycle coarse solve on level `l` (Notay & Vassilevski 2008, Algorithm 2.1): two steps of flexible
    /// CG on A_l x = b_l, each preconditioned by a cycle on level l, the second skipped when the first
    /// already reduces the residual by 4. Result in grids[l].x.
    fn kstep(&mut self, l: usize) {
        {
            let g = &mut self.grids[l];
            let (kb, b) = (&mut g.kb, &g.b);
            kb.copy_from_slice(b);
        }
        self.cycle(l);
        let (alpha1, rho1, bnorm2, rt2) = {
            let g = &mut self.grids[l];
            let mut c1 = std::mem::take(&mut g.c1);
            let mut v1 = std::mem::take(&mut g.v1);
            c1.copy_from_slice(&g.x);
            g.apply(&c1, &mut v1);
            let rho1: f64 = c1.iter().zip(&v1).map(|(a, b)| a * b).sum();
            let alpha1: f64 = c1.iter().zip(&g.kb).map(|(a, b)| a * b).sum();
            let bnorm2: f64 = g.kb.iter().map(|v| v * v).sum();
            let mut rt2 = 0.0;
            if rho1 > 0.0 {
                let s = alpha1 / rho1;
                // second right-hand side: the residual after the first step, in b
                for ((bv, kv), vv) in g.b.iter_mut().zip(&g.kb).zip(&v1) {
                    *bv = kv - s * vv;
                    rt2 += *bv * *bv;
                }
            }
            g.c1 = c1;
            g.v1 = v1;
            (alpha1, rho1, bnorm2, rt2)
        };
        if !(rho1 > 0.0) {
            self.grids[l].x.iter_mut().for_each(|v| *v = 0.0);
            return;
        }
        let s1 = alpha1 / rho1;
        if rt2 <= 0.0625 * bnorm2 {
            let g = &mut self.grids[l];
            for (x, c) in g.x.iter_mut().zip(&g.c1) {
                *x = s1 * c;
            }
            return;
        }
        self.cycle(l);
        let g = &mut self.grids[l];
        let mut v2 = std::mem::take(&mut g.v2);
        g.apply(&g.x, &mut v2);
        let (mut gamma, mut beta, mut alpha2) = (0.0, 0.0, 0.0);
        for i in 0..v2.len() {
            let c2 = g.x[i];
            gamma += c2 * g.v1[i];
            beta += c2 * v2[i];
            alpha2 += c2 * g.b[i];
        }
        g.v2 = v2;
        let rho2 = beta - gamma * gamma / rho1;
        if !(rho2 > 0.0) {
            for (x, c) in g.x.iter_mut().zip(&g.c1) {
                *x = s1 * c;
            }
            return;
        }
        let a1 = s1 - gamma * alpha2 / (rho1 * rho2);
        let a2 = alpha2 / rho2;
        for (x, c) in g.x.iter_mut().zip(&g.c1) {
            *x = a1 * c + a2 * *x;
        }
    }

    /// Solve A x = b by PCG from the guess in x, to ‖r‖₂ ≤ tol ‖b‖₂. Returns the iteration count, or
    /// `Err(relative residual)` after `max_iter` iterations.
    pub fn solve(&mut self, b: &[f64], x: &mut [f64], tol: f64, max_iter: usize) -> Result<usize, f64> {
        let n = b.len();
        let bnorm = b.iter().map(|v| v * v).sum::<f64>().sqrt();
        if bnorm == 0.0 {
            x.iter_mut().for_each(|v| *v = 0.0);
            return Ok(0);
        }
        let mut r = vec![0.0; n];
        let mut z = vec![0.0; n];
        let mut p = vec![0.0; n];
        let mut q = vec![0.0; n];
        let flexible = kcycle();
        let mut z_old = if flexible { vec![0.0; n] } else { Vec::new() };
        self.grids[0].apply(x, &mut r);
        for c in 0..n {
            r[c] = if self.active(c) { b[c] - r[c] } else { 0.0 };
        }
        let mut rnorm = r.iter().map(|v| v * v).sum::<f64>().sqrt();
        if rnorm <= tol * bnorm {
            return Ok(0);
        }
        self.precondition(&r, &mut z);
        p.copy_from_slice(&z);
        let mut rz: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
        for it in 1..=max_iter {
            self.grids[0].apply(&p, &mut q);
            let pq: f64 = p.iter().zip(&q).map(|(a, b)| a * b).sum();
            if !(pq > 0.0) {
                return Err(rnorm / bnorm);
            }
            let alpha = rz / pq;
            for c in 0..n {
                x[c] += alpha * p[c];
                r[c] -= alpha * q[c];
            }
            rnorm = r.iter().map(|v| v * v).sum::<f64>().sqrt();
            if trace() && it % 10 == 0 {
                eprintln!("  it {it}: {:.3e}", rnorm / bnorm);
            }
            if rnorm <= tol * bnorm {
                return Ok(it);
            }
            if flexible {
                z_old.copy_from_slice(&z);
            }
            self.precondition(&r, &mut z);
            let rz_new: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
            // flexible CG (Notay 2000): the K-cycle preconditioner varies between iterations, so β uses
            // r·(z − z_old) (Polak–Ribière form), which equals r·z for a fixed SPD preconditioner
            let beta = if flexible {
                let rzo: f64 = r.iter().zip(&z_old).map(|(a, b)| a * b).sum();
                (rz_new - rzo) / rz
            } else {
                rz_new / rz
            };
            rz = rz_new;
            for c in 0..n {
                p[c] = z[c] + beta * p[c];
            }
        }
        Err(rnorm / bnorm)
    }
}

/// Right-hand side of the cell problem (per cell, in the FV "flux × length" units of the operator):
/// b_c = Δ_⊥ (s_e − s_w) with s = −g³_f (pressure) or g_f (shear) on the faces normal to `dir`; mirror
/// boundary faces carry the boundary cell's own value (the mirror image's face).
pub(crate) fn rhs(gap: &Gap, dir: Dir, kind: Kind, b: &mut [f64]) {
    let (nx, ny) = (gap.nx, gap.ny);
    let face = |c: usize| -> f64 {
        match (dir, kind) {
            (Dir::X, Kind::Pressure) => -gap.kx[c],
            (Dir::X, Kind::Shear) => gap.gx[c],
            (Dir::Y, Kind::Pressure) => -gap.ky[c],
            (Dir::Y, Kind::Shear) => gap.gy[c],
        }
    };
    let cell = |c: usize| -> f64 {
        match kind {
            Kind::Pressure => -gap.k[c],
            Kind::Shear => gap.g[c],
        }
    };
    for i in 0..ny {
        for j in 0..nx {
            let c = i * nx + j;
            let (se, sw, len) = match dir {
                Dir::X => {
                    let w = i * nx + (j + nx - 1) % nx;
                    let se = if j + 1 == nx && !gap.periodic { cell(c) } else { face(c) };
                    let sw = if j == 0 && !gap.periodic { cell(c) } else { face(w) };
                    (se, sw, gap.dy)
                }
                Dir::Y => {
                    let s = ((i + ny - 1) % ny) * nx + j;
                    let se = if i + 1 == ny && !gap.periodic { cell(c) } else { face(c) };
                    let sw = if i == 0 && !gap.periodic { cell(c) } else { face(s) };
                    (se, sw, gap.dx)
                }
            };
            b[c] = len * (se - sw);
        }
    }
}

/// Face averages of a solved cell problem along `dir`: returns (⟨g³_f (1 − G_f)⟩, ⟨g_f (1 − G_f)⟩,
/// ⟨g³_f G_f⟩, ⟨g_f G_f⟩) with G_f the face gradient of u along `dir`, over the faces normal to `dir`
/// (mirror boundary faces, at half-cell distance from u = 0, weigh ½: they are shared with the image).
///
/// The last mean (φ_fs) takes only faces with g_f ≥ `cut`: near a contact line the local shear stress of
/// the Couette problem grows like 1/h_T and its mean diverges logarithmically, so, like φ_f, it needs
/// Patir & Cheng's cut-off h_T ≥ 0.01σ.
pub(crate) fn face_means(gap: &Gap, dir: Dir, u: &[f64], cut: f64) -> [f64; 4] {
    let (nx, ny) = (gap.nx, gap.ny);
    let mut acc = [0.0f64; 4];
    let mut add = |wgt: f64, k: f64, g: f64, grad: f64| {
        acc[0] += wgt * k * (1.0 - grad);
        acc[1] += wgt * g * (1.0 - grad);
        acc[2] += wgt * k * grad;
        if g >= cut {
            acc[3] += wgt * g * grad;
        }
    };
    let d = match dir {
        Dir::X => gap.dx,
        Dir::Y => gap.dy,
    };
    for i in 0..ny {
        for j in 0..nx {
            let c = i * nx + j;
            let (last, first, nb, kf, gf) = match dir {
                Dir::X => (j + 1 == nx, j == 0, i * nx + (j + 1) % nx, gap.kx[c], gap.gx[c]),
                Dir::Y => (i + 1 == ny, i == 0, ((i + 1) % ny) * nx + j, gap.ky[c], gap.gy[c]),
            };
            if gap.periodic || !last {
                if kf > 0.0 {
                    add(1.0, kf, gf, (u[nb] - u[c]) / d);
                }
            } else if gap.k[c] > 0.0 {
                // east/north mirror face: u = 0 at half-cell distance
                add(0.5, gap.k[c], gap.g[c], (0.0 - u[c]) / (0.5 * d));
            }
            if !gap.periodic && first && gap.k[c] > 0.0 {
                add(0.5, gap.k[c], gap.g[c], (u[c] - 0.0) / (0.5 * d));
            }
        }
    }
    let n = (nx * ny) as f64;
    acc.map(|v| v / n)
}

/// West, east, south and north neighbours of cell `c` on an `nx × ny` row-major grid, wrapping periodically.
fn periodic_neighbours(c: usize, nx: usize, ny: usize) -> (usize, usize, usize, usize) {
    let (i, j) = (c / nx, c % nx);
    (
        i * nx + (j + nx - 1) % nx,
        i * nx + (j + 1) % nx,
        ((i + ny - 1) % ny) * nx + j,
        ((i + 1) % ny) * nx + j,
    )
}
