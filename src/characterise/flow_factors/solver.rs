//! The local Reynolds cell problems on the rough gap and their solver.
//!
//! Finite volumes on the scan grid (one cell per height sample), 5-point stencil, face conductance the
//! harmonic mean of the two cells' g³ (g = h_T/h, zero where either cell is in contact), solved by flexible
//! conjugate gradients (Notay 2000) preconditioned by one K-cycle of an aggregation algebraic multigrid
//! (Notay & Vassilevski 2008; the AGMG scheme):
//!
//! * aggregates by strength of connection (Vaněk, Mandel & Brezina 1996, passes 1–3), piecewise-constant
//!   prolongation, Galerkin coarse operators Pᵀ A P (sparse, any level), so contact cells (zero
//!   conductance) stay out of every level and clusters hanging on nearly closed bottlenecks keep their own
//!   aggregates: these are the slow modes near percolation that a plain 2×2 aggregation cannot represent
//!   (it needed 350–480 iterations at H = 0.5 on a 512² Gaussian scan; this scheme needs 20–30);
//! * forward Gauss–Seidel before and backward Gauss–Seidel after each coarse correction; on the levels
//!   between the finest and the coarsest the coarse problem is solved by two flexible-CG steps each
//!   preconditioned by the next cycle (the K-cycle, which makes unsmoothed aggregation converge
//!   independently of the number of levels), the second step skipped when the first reduces the residual
//!   by 4;
//! * dense Cholesky on the coarsest level (≤ 400 unknowns).
//!
//! The fine level stays a structured 5-point operator (no index arrays in the most expensive sweeps).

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

/// The fine grid: a symmetric 5-point operator with couplings to the east and north neighbours (wrapping;
/// zero couplings where there is no face) and a diagonal leak (Dirichlet faces and pinned neighbours).
/// Row c: diag_c u_c − Σ a_cn u_n. Structured, so the smoother and the product need no index arrays.
struct Grid {
    nx: usize,
    ny: usize,
    ax: Vec<f64>,
    ay: Vec<f64>,
    inv_diag: Vec<f64>,
    diag: Vec<f64>,
    // workspace
    b: Vec<f64>,
    x: Vec<f64>,
    r: Vec<f64>,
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
            inv_diag,
            diag,
            b: vec![0.0; n],
            x: vec![0.0; n],
            r: vec![0.0; n],
        }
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

    /// The same operator as a sparse matrix (for the aggregation setup).
    fn to_csr(&self) -> Csr {
        let (nx, ny) = (self.nx, self.ny);
        let n = nx * ny;
        let mut ptr = Vec::with_capacity(n + 1);
        let mut col = Vec::with_capacity(4 * n);
        let mut val = Vec::with_capacity(4 * n);
        let mut diag = self.diag.clone();
        ptr.push(0);
        for c in 0..n {
            if self.inv_diag[c] != 0.0 {
                let (w, e, so, no) = periodic_neighbours(c, nx, ny);
                for (nb, a) in [(w, self.ax[w]), (e, self.ax[c]), (so, self.ay[so]), (no, self.ay[c])] {
                    if a == 0.0 {
                        continue;
                    }
                    if nb == c {
                        // a 1-wide periodic grid couples a cell to itself: fold into the diagonal
                        diag[c] -= a;
                    } else if let Some(k) = (ptr[c]..col.len()).find(|&k| col[k] == nb as u32) {
                        // a 2-wide periodic grid reaches the same neighbour through both faces
                        val[k] += a;
                    } else {
                        col.push(nb as u32);
                        val.push(a);
                    }
                }
            }
            ptr.push(col.len());
        }
        Csr::new(ptr, col, val, diag)
    }
}

/// Marks "no aggregate" (inactive rows: contact or pinned cells).
const NONE: u32 = u32::MAX;

/// A coarse level: symmetric sparse operator, row i: diag_i x_i − Σ_j a_ij x_j (a_ij ≥ 0 off the
/// diagonal), its aggregation into the next level, and workspace.
struct Csr {
    ptr: Vec<usize>,
    col: Vec<u32>,
    val: Vec<f64>,
    diag: Vec<f64>,
    inv_diag: Vec<f64>,
    /// aggregate (row of the next level) of each row, NONE when inactive
    agg: Vec<u32>,
    b: Vec<f64>,
    x: Vec<f64>,
    r: Vec<f64>,
    /// K-cycle workspace: the level's right-hand side, the first preconditioned direction and the images
    /// of both directions under A
    kb: Vec<f64>,
    c1: Vec<f64>,
    v1: Vec<f64>,
    v2: Vec<f64>,
}

impl Csr {
    fn new(ptr: Vec<usize>, col: Vec<u32>, val: Vec<f64>, diag: Vec<f64>) -> Self {
        let n = diag.len();
        let inv_diag = diag.iter().map(|&d| if d > 0.0 { 1.0 / d } else { 0.0 }).collect();
        Self {
            ptr,
            col,
            val,
            diag,
            inv_diag,
            agg: Vec::new(),
            b: vec![0.0; n],
            x: vec![0.0; n],
            r: vec![0.0; n],
            kb: Vec::new(),
            c1: Vec::new(),
            v1: Vec::new(),
            v2: Vec::new(),
        }
    }

    fn n(&self) -> usize {
        self.diag.len()
    }

    fn alloc_krylov(&mut self) {
        let n = self.n();
        self.kb = vec![0.0; n];
        self.c1 = vec![0.0; n];
        self.v1 = vec![0.0; n];
        self.v2 = vec![0.0; n];
    }

    fn apply(&self, u: &[f64], y: &mut [f64]) {
        for i in 0..self.n() {
            let mut s = self.diag[i] * u[i];
            for k in self.ptr[i]..self.ptr[i + 1] {
                s -= self.val[k] * u[self.col[k] as usize];
            }
            y[i] = if self.inv_diag[i] == 0.0 { 0.0 } else { s };
        }
    }

    #[inline]
    fn relax(&mut self, i: usize) {
        let id = self.inv_diag[i];
        if id == 0.0 {
            return;
        }
        let mut s = self.b[i];
        for k in self.ptr[i]..self.ptr[i + 1] {
            s += self.val[k] * self.x[self.col[k] as usize];
        }
        self.x[i] = s * id;
    }

    fn gs_forward(&mut self) {
        for i in 0..self.n() {
            self.relax(i);
        }
    }

    fn gs_backward(&mut self) {
        for i in (0..self.n()).rev() {
            self.relax(i);
        }
    }

    fn residual(&mut self) {
        let mut r = std::mem::take(&mut self.r);
        self.apply(&self.x, &mut r);
        for (rv, bv) in r.iter_mut().zip(&self.b) {
            *rv = bv - *rv;
        }
        self.r = r;
    }

    /// Strength-of-connection aggregation (Vaněk, Mandel & Brezina 1996): j is a strong neighbour of i
    /// when a_ij ≥ θ max_k a_ik and a_ij ≥ θ max_k a_jk (θ = ¼; both sides, so a face between a well-open
    /// cell and a nearly closed one is weak). Pass 1: a row whose strong neighbours are all free becomes a
    /// root and takes them; pass 2: a free row joins the pass-1 aggregate of its strongest strong
    /// neighbour; pass 3: a row still free joins the aggregate of its strongest neighbour, or starts one.
    /// Returns the aggregate of each row (NONE for inactive rows) and the number of aggregates.
    fn aggregate(&self) -> (Vec<u32>, usize) {
        const THETA: f64 = 0.25;
        let n = self.n();
        let rowmax: Vec<f64> = (0..n)
            .map(|i| {
                self.val[self.ptr[i]..self.ptr[i + 1]]
                    .iter()
                    .copied()
                    .fold(0.0, f64::max)
            })
            .collect();
        let strong = |i: usize, k: usize| {
            let a = self.val[k];
            a >= THETA * rowmax[i] && a >= THETA * rowmax[self.col[k] as usize]
        };
        let mut agg = vec![NONE; n];
        let mut nc = 0u32;
        // pass 1: a root whose strong neighbours are all free takes them
        for i in 0..n {
            if self.inv_diag[i] == 0.0 || agg[i] != NONE {
                continue;
            }
            let mut any = false;
            let mut free = true;
            for k in self.ptr[i]..self.ptr[i + 1] {
                if strong(i, k) {
                    any = true;
                    if agg[self.col[k] as usize] != NONE {
                        free = false;
                        break;
                    }
                }
            }
            if any && free {
                agg[i] = nc;
                for k in self.ptr[i]..self.ptr[i + 1] {
                    if strong(i, k) {
                        agg[self.col[k] as usize] = nc;
                    }
                }
                nc += 1;
            }
        }
        // pass 2: join the aggregate of the strongest strong neighbour (aggregated in pass 1)
        let first = agg.clone();
        for i in 0..n {
            if self.inv_diag[i] == 0.0 || agg[i] != NONE {
                continue;
            }
            let mut best = (0.0, NONE);
            for k in self.ptr[i]..self.ptr[i + 1] {
                let j = self.col[k] as usize;
                if strong(i, k) && first[j] != NONE && self.val[k] > best.0 {
                    best = (self.val[k], first[j]);
                }
            }
            agg[i] = best.1;
        }
        // pass 3: the rest join their strongest aggregated neighbour, or start an aggregate
        for i in 0..n {
            if self.inv_diag[i] == 0.0 || agg[i] != NONE {
                continue;
            }
            let mut best = (0.0, NONE);
            for k in self.ptr[i]..self.ptr[i + 1] {
                let j = self.col[k] as usize;
                if agg[j] != NONE && self.val[k] > best.0 {
                    best = (self.val[k], agg[j]);
                }
            }
            agg[i] = if best.1 != NONE {
                best.1
            } else {
                nc += 1;
                nc - 1
            };
        }
        (agg, nc as usize)
    }

    /// Aggregate the rows (sets `self.agg`, see [`Csr::aggregate`]) and return the Galerkin coarse
    /// operator Pᵀ A P of the piecewise-constant prolongation P.
    fn coarsen(&mut self) -> Csr {
        let (agg, nc) = self.aggregate();
        // members of each aggregate
        let mut mptr = vec![0usize; nc + 1];
        for &a in &agg {
            if a != NONE {
                mptr[a as usize + 1] += 1;
            }
        }
        for c in 0..nc {
            mptr[c + 1] += mptr[c];
        }
        let mut fill = mptr.clone();
        let mut members = vec![0u32; mptr[nc]];
        for (i, &a) in agg.iter().enumerate() {
            if a != NONE {
                members[fill[a as usize]] = i as u32;
                fill[a as usize] += 1;
            }
        }
        // Galerkin product, row by row with a dense accumulator
        let mut acc = vec![0.0; nc];
        let mut mark = vec![usize::MAX; nc];
        let mut ptr = Vec::with_capacity(nc + 1);
        let mut col: Vec<u32> = Vec::new();
        let mut val = Vec::new();
        let mut diag = vec![0.0; nc];
        ptr.push(0);
        for c in 0..nc {
            let start = col.len();
            let mut d = 0.0;
            for &i in &members[mptr[c]..mptr[c + 1]] {
                let i = i as usize;
                d += self.diag[i];
                for k in self.ptr[i]..self.ptr[i + 1] {
                    let a = agg[self.col[k] as usize];
                    if a == NONE {
                        continue;
                    }
                    if a as usize == c {
                        d -= self.val[k];
                    } else if mark[a as usize] != c {
                        mark[a as usize] = c;
                        acc[a as usize] = self.val[k];
                        col.push(a);
                    } else {
                        acc[a as usize] += self.val[k];
                    }
                }
            }
            for &a in &col[start..] {
                val.push(acc[a as usize]);
            }
            // rounding can leave a tiny negative diagonal when all couplings are internal; the leak sum
            // is what remains, so clamp at 0
            diag[c] = d.max(0.0);
            ptr.push(col.len());
        }
        self.agg = agg;
        Csr::new(ptr, col, val, diag)
    }
}

/// Dense Cholesky factor of the coarsest level (inactive rows replaced by identity).
struct Dense {
    n: usize,
    l: Vec<f64>,
}

impl Dense {
    fn new(g: &Csr) -> Self {
        let n = g.n();
        let mut a = vec![0.0; n * n];
        for c in 0..n {
            if g.inv_diag[c] == 0.0 {
                a[c * n + c] = 1.0;
                continue;
            }
            a[c * n + c] += g.diag[c];
            for k in g.ptr[c]..g.ptr[c + 1] {
                a[c * n + g.col[k] as usize] -= g.val[k];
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
    /// the fine operator (structured)
    fine: Grid,
    /// levels[0] is the fine operator as a sparse matrix (its `agg` maps the fine cells to levels[1]);
    /// the last level is solved by `coarse`
    levels: Vec<Csr>,
    coarse: Option<Dense>,
    /// label of each cell's component (usize::MAX for contact)
    label: Vec<usize>,
    /// pinned cell per component (usize::MAX when the component touches a Dirichlet boundary)
    pin: Vec<usize>,
}

/// Coarsest level size (unknowns) solved densely.
const COARSE_MAX: usize = 400;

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
        let fine = Grid::new(nx, ny, ax, ay, leak);
        let mut levels = vec![fine.to_csr()];
        loop {
            let last = levels.last_mut().expect("at least the fine level");
            let m = last.n();
            if m <= COARSE_MAX {
                break;
            }
            let c = last.coarsen();
            if c.n() * 10 > m * 9 {
                // no real coarsening (almost all rows isolated): keep it as the coarsest level if it is
                // small enough for the dense factor, else stop at the previous one
                if c.n() <= 4 * COARSE_MAX {
                    levels.push(c);
                } else {
                    levels.last_mut().expect("non-empty").agg.clear();
                }
                break;
            }
            levels.push(c);
        }
        let nl = levels.len();
        // levels 1 … nl−2 are solved by two flexible-CG steps (the coarsest one exactly)
        for g in levels.iter_mut().take(nl.saturating_sub(1)).skip(1) {
            g.alloc_krylov();
        }
        let last = levels.last().expect("non-empty");
        let coarse = (last.n() <= 4 * COARSE_MAX).then(|| Dense::new(last));
        Self {
            fine,
            levels,
            coarse,
            label,
            pin,
        }
    }

    /// Whether the cell is an unknown (wetted and not pinned).
    pub fn active(&self, c: usize) -> bool {
        self.fine.inv_diag[c] != 0.0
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

    /// z = M⁻¹ r: one K-cycle.
    fn precondition(&mut self, r: &[f64], z: &mut [f64]) {
        if self.levels.len() == 1 {
            // the fine grid is the coarsest level
            let f = &mut self.fine;
            for (c, (bv, &rv)) in f.b.iter_mut().zip(r).enumerate() {
                *bv = if f.inv_diag[c] == 0.0 { 0.0 } else { rv };
            }
            match &self.coarse {
                Some(d) => d.solve(&f.b, z),
                None => z.copy_from_slice(&f.b),
            }
            return;
        }
        self.fine.b.copy_from_slice(r);
        // pre-smoothing and restriction on the structured fine grid
        {
            let f = &mut self.fine;
            f.x.iter_mut().for_each(|v| *v = 0.0);
            f.gs_forward();
            f.residual();
            let (l0, rest) = self.levels.split_at_mut(1);
            let c = &mut rest[0];
            c.b.iter_mut().for_each(|v| *v = 0.0);
            for (&a, &rv) in l0[0].agg.iter().zip(&self.fine.r) {
                if a != NONE {
                    c.b[a as usize] += rv;
                }
            }
        }
        self.coarse_solve(1);
        {
            let c = &self.levels[1];
            let f = &mut self.fine;
            for (x, &a) in f.x.iter_mut().zip(&self.levels[0].agg) {
                if a != NONE {
                    *x += c.x[a as usize];
                }
            }
            f.gs_backward();
        }
        z.copy_from_slice(&self.fine.x);
    }

    /// levels[l].x ≈ A_l⁻¹ levels[l].b: exact on the coarsest level, a K-step or a cycle otherwise.
    fn coarse_solve(&mut self, l: usize) {
        if l + 1 < self.levels.len() && !self.levels[l].kb.is_empty() {
            self.kstep(l);
        } else {
            self.cycle(l);
        }
    }

    /// One cycle on level l ≥ 1: levels[l].x ≈ A_l⁻¹ levels[l].b (levels[l].b is not modified, except
    /// zeroed on inactive rows of the coarsest level).
    fn cycle(&mut self, l: usize) {
        let nl = self.levels.len();
        if l == nl - 1 {
            let g = &mut self.levels[l];
            for (c, v) in g.b.iter_mut().enumerate() {
                if g.inv_diag[c] == 0.0 {
                    *v = 0.0;
                }
            }
            match &self.coarse {
                Some(d) => {
                    let mut x = std::mem::take(&mut g.x);
                    d.solve(&g.b, &mut x);
                    g.x = x;
                }
                None => {
                    // coarsening stalled on a level too large to factor: symmetric Gauss–Seidel sweeps
                    g.x.iter_mut().for_each(|v| *v = 0.0);
                    for _ in 0..10 {
                        g.gs_forward();
                        g.gs_backward();
                    }
                }
            }
            return;
        }
        {
            let (fine, rest) = self.levels.split_at_mut(l + 1);
            let f = &mut fine[l];
            let c = &mut rest[0];
            f.x.iter_mut().for_each(|v| *v = 0.0);
            f.gs_forward();
            f.residual();
            c.b.iter_mut().for_each(|v| *v = 0.0);
            for (&a, &rv) in f.agg.iter().zip(&f.r) {
                if a != NONE {
                    c.b[a as usize] += rv;
                }
            }
        }
        self.coarse_solve(l + 1);
        let (fine, rest) = self.levels.split_at_mut(l + 1);
        let f = &mut fine[l];
        let c = &rest[0];
        for (x, &a) in f.x.iter_mut().zip(&f.agg) {
            if a != NONE {
                *x += c.x[a as usize];
            }
        }
        f.gs_backward();
    }

    /// K-cycle coarse solve on level `l` (Notay & Vassilevski 2008, Algorithm 2.1): two steps of flexible
    /// CG on A_l x = b_l, each preconditioned by a cycle on level l, the second skipped when the first
    /// already reduces the residual by 4. Result in levels[l].x.
    fn kstep(&mut self, l: usize) {
        {
            let g = &mut self.levels[l];
            let (kb, b) = (&mut g.kb, &g.b);
            kb.copy_from_slice(b);
        }
        self.cycle(l);
        let (alpha1, rho1, bnorm2, rt2) = {
            let g = &mut self.levels[l];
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
            self.levels[l].x.iter_mut().for_each(|v| *v = 0.0);
            return;
        }
        let s1 = alpha1 / rho1;
        if rt2 <= 0.0625 * bnorm2 {
            let g = &mut self.levels[l];
            for (x, c) in g.x.iter_mut().zip(&g.c1) {
                *x = s1 * c;
            }
            return;
        }
        self.cycle(l);
        let g = &mut self.levels[l];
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
        let mut z_old = vec![0.0; n];
        self.fine.apply(x, &mut r);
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
            self.fine.apply(&p, &mut q);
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
            if rnorm <= tol * bnorm {
                return Ok(it);
            }
            z_old.copy_from_slice(&z);
            self.precondition(&r, &mut z);
            let rz_new: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
            // flexible CG (Notay 2000): the K-cycle preconditioner varies between iterations, so β uses
            // r·(z − z_old) (Polak–Ribière form), which equals r·z for a fixed SPD preconditioner
            let rzo: f64 = r.iter().zip(&z_old).map(|(a, b)| a * b).sum();
            let beta = (rz_new - rzo) / rz;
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Seeded correlated Gaussian-like heights (white noise smoothed by three periodic 5 × 5 box
    /// filters), zero mean, unit RMS, row-major n × n.
    fn heights(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut z: Vec<f64> = (0..n * n).map(|_| rng.random::<f64>() - 0.5).collect();
        let mut t = vec![0.0; n * n];
        for _ in 0..3 {
            for i in 0..n {
                for j in 0..n {
                    let mut s = 0.0;
                    for di in 0..5 {
                        for dj in 0..5 {
                            s += z[((i + n + di - 2) % n) * n + (j + n + dj - 2) % n];
                        }
                    }
                    t[i * n + j] = s;
                }
            }
            std::mem::swap(&mut z, &mut t);
        }
        let m = z.iter().sum::<f64>() / (n * n) as f64;
        let r = (z.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n * n) as f64).sqrt();
        z.iter().map(|v| (v - m) / r).collect()
    }

    /// Near percolation (H = 0.5: about 30 % of the cells in contact, clusters hanging on nearly closed
    /// bottlenecks) the four cell problems converge from a cold start within a small iteration cap, and
    /// the answer satisfies the system: the residual recomputed from scratch (not PCG's recursive one) is
    /// within the tolerance.
    #[test]
    fn near_percolation_the_multigrid_solve_converges_fast() {
        let n = 128;
        let z = heights(n, 7);
        for periodic in [false, true] {
            let g: Vec<f64> = z
                .iter()
                .map(|&v| (1.0 - v / 0.5).max(0.0))
                .map(|g| if g < super::super::G_CLOSED { 0.0 } else { g })
                .collect();
            let contact = g.iter().filter(|&&v| v == 0.0).count() as f64 / (n * n) as f64;
            assert!(contact > 0.25, "contact fraction {contact}");
            let gap = Gap::new(g, n, n, 1e-6, 1e-6, periodic);
            for dir in [Dir::X, Dir::Y] {
                for kind in [Kind::Pressure, Kind::Shear] {
                    let mut p = CellProblem::new(&gap, dir);
                    let mut b = vec![0.0; n * n];
                    rhs(&gap, dir, kind, &mut b);
                    for (c, v) in b.iter_mut().enumerate() {
                        if !p.active(c) {
                            *v = 0.0;
                        }
                    }
                    let mut u = vec![0.0; n * n];
                    // 60: measured 19–32 here (tolerance 1e-8), margin for rounding differences; a coarse
                    // space blind to the bottleneck clusters needs far more (350–480 on the 512² benchmark)
                    let it = p.solve(&b, &mut u, 1e-8, 60);
                    assert!(it.is_ok(), "{dir:?} {kind:?} periodic {periodic}: {it:?}");
                    let mut au = vec![0.0; n * n];
                    p.fine.apply(&u, &mut au);
                    let (mut r2, mut b2) = (0.0, 0.0);
                    for c in 0..n * n {
                        if p.active(c) {
                            r2 += (b[c] - au[c]).powi(2);
                            b2 += b[c] * b[c];
                        }
                    }
                    // 1e-7: PCG stops at 1e-8; the recursive residual may drift from the true one by
                    // rounding, not by more than a factor 10 here
                    assert!(
                        (r2 / b2).sqrt() < 1e-7,
                        "{dir:?} {kind:?}: true residual {}",
                        (r2 / b2).sqrt()
                    );
                }
            }
        }
    }
}
