//! Neighbour search: a dense cell-linked list rebuilt by counting sort.
//!
//! Cells are at least `reach` wide, so every point within reach of a
//! particle lies in the 3^D cells around its own. Particles are sorted by cell
//! (the grid's axis 0 fastest), and the caller reorders its arrays with the
//! permutation; then the three cells of a row are one contiguous index range.
//! The grid's axes are the domain's, reordered so that a chosen one is the
//! slowest (`CellGrid::with_slowest_axis`); below, "x" is the grid's fastest
//! axis and "the last axis" its slowest. A pair is a
//! neighbour pair when r < radius (strictly: the kernels vanish at the support).
//!
//! The grid may be queried after the particles moved: a query of radius
//! `reach - 2 d` is exact as long as no particle moved more than d since the
//! sort, because each particle is looked up in the cell it was sorted into
//! (`home`) and separations are taken to the nearest periodic image (the
//! minimum image convention; Allen & Tildesley, Computer Simulation of
//! Liquids, 1987, Sec. 1.5.2), which stays right when a particle wraps.

use nalgebra::SVector;
use rayon::prelude::*;

use crate::error::SimError;

/// Refuse grids that would take more memory than the particles themselves
/// many times over: a domain much larger than the particles' extent.
const MAX_CELLS: usize = 1 << 26;

/// A contiguous range of candidate neighbours (sorted order).
#[derive(Clone, Copy, Debug)]
pub struct CandidateRange {
    pub start: usize,
    pub end: usize,
}

#[derive(Clone, Debug)]
pub struct CellGrid<const D: usize> {
    lo: SVector<f64, D>,
    /// Domain lengths, the periods of periodic axes [m].
    lengths: SVector<f64, D>,
    /// Half the period on periodic axes, infinity on the others [m].
    half_period: SVector<f64, D>,
    /// The grid's axes, fastest first: grid axis g is the domain's axis
    /// axes[g]. cell_size, dims and periodic are in grid order; lo, lengths
    /// and half_period in the domain's.
    axes: [usize; D],
    cell_size: SVector<f64, D>,
    dims: [usize; D],
    periodic: [bool; D],
    /// Particles of cell c (after reordering) are cell_start[c]..cell_start[c+1].
    cell_start: Vec<u32>,
    cell_of: Vec<u32>,
    /// The cell each particle was sorted into (sorted order).
    home: Vec<u32>,
    counts: Vec<u32>,
}

impl<const D: usize> CellGrid<D> {
    /// A grid over the box [lo, hi) with cells at least `reach` wide.
    /// Periodic axes get exactly the number of cells that tile the period.
    /// The last axis is the slowest of the sorted order.
    pub fn new(lo: SVector<f64, D>, hi: SVector<f64, D>, reach: f64, periodic: [bool; D]) -> Result<CellGrid<D>, SimError> {
        CellGrid::with_slowest_axis(lo, hi, reach, periodic, D - 1)
    }

    /// `new`, with axis `slowest` of the domain the slowest of the sorted
    /// order: the axis the planes of `plane_range` are stacked along, and
    /// so the axis `StripePlan` cuts the particles along.
    pub fn with_slowest_axis(
        lo: SVector<f64, D>,
        hi: SVector<f64, D>,
        reach: f64,
        periodic: [bool; D],
        slowest: usize,
    ) -> Result<CellGrid<D>, SimError> {
        assert!(slowest < D);
        let mut axes = [0usize; D];
        for (g, axis) in (0..D).filter(|&d| d != slowest).chain(std::iter::once(slowest)).enumerate() {
            axes[g] = axis;
        }
        let lengths = hi - lo;
        let mut dims = [0usize; D];
        let mut cell_size = SVector::<f64, D>::zeros();
        let mut n_cells = 1usize;
        for (g, &d) in axes.iter().enumerate() {
            let n = (lengths[d] / reach).floor().max(1.0);
            if n > MAX_CELLS as f64 {
                return Err(SimError::invalid("domain", "the domain is too large for the cell grid; shrink it around the particles"));
            }
            dims[g] = n as usize;
            if periodic[d] && dims[g] < 3 {
                return Err(SimError::invalid(
                    "periodic",
                    &format!(
                        "a periodic axis must be at least 3 neighbour-search cells long (axis {d}: {} m, cells at least {reach} m: the kernel support and its skin)",
                        lengths[d]
                    ),
                ));
            }
            cell_size[g] = lengths[d] / n;
            n_cells = n_cells.saturating_mul(dims[g]);
        }
        if n_cells > MAX_CELLS {
            return Err(SimError::invalid("domain", "the domain is too large for the cell grid; shrink it around the particles"));
        }
        let half_period = SVector::<f64, D>::from_fn(|d, _| if periodic[d] { 0.5 * lengths[d] } else { f64::INFINITY });
        Ok(CellGrid {
            lo,
            lengths,
            half_period,
            axes,
            cell_size,
            dims,
            periodic: axes.map(|d| periodic[d]),
            cell_start: vec![0; n_cells + 1],
            cell_of: Vec::new(),
            home: Vec::new(),
            counts: vec![0; n_cells],
        })
    }

    pub fn n_cells(&self) -> usize {
        self.counts.len()
    }

    #[inline]
    fn coords(&self, x: &SVector<f64, D>) -> [usize; D] {
        let mut c = [0usize; D];
        for (g, &d) in self.axes.iter().enumerate() {
            // The saturating cast truncates, which is floor for f >= 0 and
            // maps f < 0 (and NaN) to 0, as the clamp wants; floor() would be
            // a libm call on the generic x86-64 target.
            let f = (x[d] - self.lo[d]) / self.cell_size[g];
            c[g] = (f as usize).min(self.dims[g] - 1);
        }
        c
    }

    #[inline]
    fn linear(&self, c: &[usize; D]) -> usize {
        let mut idx = 0;
        for d in (0..D).rev() {
            idx = idx * self.dims[d] + c[d];
        }
        idx
    }

    /// The cell coordinates of particle `a`'s home cell.
    #[inline]
    fn home_coords(&self, a: usize) -> [usize; D] {
        self.coords_of(self.home[a] as usize)
    }

    /// The coordinates of the cell of linear index `cell`.
    #[inline]
    fn coords_of(&self, cell: usize) -> [usize; D] {
        let mut c = [0usize; D];
        let mut idx = cell;
        for (c, n) in c.iter_mut().zip(&self.dims) {
            *c = idx % n;
            idx /= n;
        }
        c
    }

    /// x_a - x_b to the nearest periodic image: exact for |r| below half a
    /// period, which holds within reach (a periodic axis has 3 cells or more).
    #[inline(always)]
    pub fn separation(&self, xa: &SVector<f64, D>, xb: &SVector<f64, D>) -> SVector<f64, D> {
        let mut r = xa - xb;
        for d in 0..D {
            if r[d] > self.half_period[d] {
                r[d] -= self.lengths[d];
            } else if r[d] < -self.half_period[d] {
                r[d] += self.lengths[d];
            }
        }
        r
    }

    /// Whether any axis is periodic (callers pick a loop without images otherwise).
    pub fn any_periodic(&self) -> bool {
        self.periodic.iter().any(|&p| p)
    }

    /// Sort particles by cell (stable counting sort). Writes into `order` the
    /// permutation: the k-th particle of the sorted order is `order[k]`.
    /// After the caller reorders its arrays by `order`, the cell ranges hold.
    pub fn sort(&mut self, positions: &[SVector<f64, D>], order: &mut Vec<u32>) {
        let n = positions.len();
        self.cell_of.resize(n, 0);
        self.home.resize(n, 0);
        let mut cell_of = std::mem::take(&mut self.cell_of);
        let grid = &*self;
        cell_of.par_iter_mut().zip(positions.par_iter()).for_each(|(c, x)| *c = grid.linear(&grid.coords(x)) as u32);
        self.counts.iter_mut().for_each(|c| *c = 0);
        for &c in &cell_of {
            self.counts[c as usize] += 1;
        }
        let mut running = 0u32;
        for (start, &count) in self.cell_start.iter_mut().zip(&self.counts) {
            *start = running;
            running += count;
        }
        *self.cell_start.last_mut().unwrap() = running;
        order.resize(n, 0);
        // Reuse counts as the write cursor of each cell.
        let n_cells = self.counts.len();
        self.counts.copy_from_slice(&self.cell_start[..n_cells]);
        for (i, &c) in cell_of.iter().enumerate() {
            let slot = &mut self.counts[c as usize];
            order[*slot as usize] = i as u32;
            self.home[*slot as usize] = c;
            *slot += 1;
        }
        self.cell_of = cell_of;
    }

    /// The contiguous ranges of candidate neighbours of particle `a` (in the
    /// sorted order), in a fixed order: the 3^D cells around its home cell.
    /// Candidates include the particle itself and points up to two cells
    /// away: the caller tests the distance. Returned as a small list so the
    /// caller's loop keeps its sums in registers.
    #[inline]
    pub fn candidate_ranges(&self, a: usize) -> RangeList {
        let mut list = RangeList::new();
        let home = self.home_coords(a);
        // Walk the 3^(D-1) rows over axes 1..D; axis 0 is contiguous in a row.
        for code in 0..3usize.pow(D as u32 - 1) {
            self.push_row(&mut list, &home, &row_offsets::<D>(code));
        }
        list
    }

    /// The contiguous ranges of candidate particles near the point `x` (in
    /// the sorted order): the 3^D cells around the cell holding x, wrapped
    /// into the domain on periodic axes and clamped to the border cells on
    /// the others. Every particle within `cell width - d` of x is among
    /// them, d being how far any particle moved since the sort: its sorted
    /// position is then less than a cell width from x.
    #[inline]
    pub fn point_ranges(&self, x: &SVector<f64, D>) -> RangeList {
        let mut list = RangeList::new();
        let home = self.coords(&self.wrapped(x));
        for code in 0..3usize.pow(D as u32 - 1) {
            self.push_row(&mut list, &home, &row_offsets::<D>(code));
        }
        list
    }

    /// `x` moved by whole periods into [lo, hi) on the periodic axes.
    #[inline]
    pub fn wrapped(&self, x: &SVector<f64, D>) -> SVector<f64, D> {
        let mut y = *x;
        for d in 0..D {
            if self.half_period[d].is_finite() {
                y[d] = self.lo[d] + (x[d] - self.lo[d]).rem_euclid(self.lengths[d]);
            }
        }
        y
    }

    /// The narrowest cell [m]: a point query of radius r is exact while no
    /// particle moved more than this minus r since the sort.
    pub fn min_cell_width(&self) -> f64 {
        self.cell_size.min()
    }

    /// Call `found(b, r)` for every particle b within `radius` of the point
    /// `x` (strictly), with r = x_b - x at the nearest periodic image. Exact
    /// while radius + (the most any particle moved since the sort) is at
    /// most `min_cell_width()`; the caller checks that.
    pub fn for_each_particle_near(
        &self,
        x: &SVector<f64, D>,
        pos: &[SVector<f64, D>],
        radius: f64,
        mut found: impl FnMut(usize, &SVector<f64, D>),
    ) {
        let radius2 = radius * radius;
        let x = self.wrapped(x);
        for range in self.point_ranges(&x).iter() {
            for (b, xb) in pos.iter().enumerate().take(range.end).skip(range.start) {
                let r = self.separation(xb, &x);
                if r.norm_squared() < radius2 {
                    found(b, &r);
                }
            }
        }
    }

    /// The half stencil of particle `a` for pair loops that evaluate each
    /// pair once: the later particles of its own cell and of the next cell
    /// along x, then every row "after" its own (the rows whose last non-zero
    /// offset is +1). Every neighbour pair lies in exactly one of the two
    /// particles' half stencils, and the rows reached belong to the
    /// particle's plane (last axis) or the next one.
    #[inline]
    pub fn forward_ranges(&self, a: usize) -> RangeList {
        let (own_end, rest) = self.forward_ranges_of_cell(self.home[a] as usize);
        let mut list = RangeList::new();
        if own_end > a + 1 {
            list.push(CandidateRange { start: a + 1, end: own_end });
        }
        for range in rest.iter() {
            list.push(*range);
        }
        list
    }

    /// What the half stencils of the particles of `cell` share: the end of
    /// the next cell along x (particle a's own range is a + 1..own_end), and
    /// the ranges of the other cells.
    #[inline]
    pub fn forward_ranges_of_cell(&self, cell: usize) -> (usize, RangeList) {
        let home = self.coords_of(cell);
        let mut rest = RangeList::new();
        let (nx, i) = (self.dims[0], home[0]);
        let mut next = home;
        next[0] = (i + 1).min(nx - 1);
        let own_end = self.cell_start[self.linear(&next) + 1] as usize;
        if self.periodic[0] && i == nx - 1 {
            let mut first = home;
            first[0] = 0;
            self.push(&mut rest, &first, &first);
        }
        for code in 0..3usize.pow(D as u32 - 1) {
            let offsets = row_offsets::<D>(code);
            if offsets[1..].iter().rev().find(|&&o| o != 0) == Some(&1) {
                self.push_row(&mut rest, &home, &offsets);
            }
        }
        (own_end, rest)
    }

    /// The home cell of particle `a` (sorted order).
    #[inline(always)]
    pub fn home(&self, a: usize) -> usize {
        self.home[a] as usize
    }

    /// The three cells around `home` along x in the row at `offsets` (axes
    /// 1..D; offsets[0] is unused), wrapped or skipped at the domain's edges.
    #[inline(always)]
    fn push_row(&self, list: &mut RangeList, home: &[usize; D], offsets: &[isize; D]) {
        let mut cell = *home;
        for d in 1..D {
            let c = home[d] as isize + offsets[d];
            let n = self.dims[d] as isize;
            cell[d] = if c < 0 {
                if !self.periodic[d] {
                    return;
                }
                (c + n) as usize
            } else if c >= n {
                if !self.periodic[d] {
                    return;
                }
                (c - n) as usize
            } else {
                c as usize
            };
        }
        let nx = self.dims[0];
        let i = home[0];
        if self.periodic[0] && i == 0 {
            cell[0] = nx - 1;
            self.push(list, &cell, &cell);
        }
        let mut first = cell;
        first[0] = i.saturating_sub(1);
        let mut last = cell;
        last[0] = (i + 1).min(nx - 1);
        self.push(list, &first, &last);
        if self.periodic[0] && i == nx - 1 {
            cell[0] = 0;
            self.push(list, &cell, &cell);
        }
    }

    /// Call `interact(b, r)` for every neighbour b of particle `a`, with
    /// r = x_a - x_b (nearest image) and |r| < radius; `a` itself is
    /// included, at r = 0, so callers write terms that vanish there.
    #[inline(always)]
    pub fn for_each_neighbor(&self, a: usize, pos: &[SVector<f64, D>], radius: f64, interact: impl FnMut(usize, &SVector<f64, D>)) {
        self.visit_ranges(self.candidate_ranges(a), a, pos, radius, interact);
    }

    /// Call `interact(b, r)` for every particle b with r = x - x_b (nearest
    /// image) and |r| < radius, `x` any point of the domain (a point outside
    /// is taken to the nearest border cell): the particles of the 3^D cells
    /// around the cell of `x`, as sorted last, in the ranges `keep(start, end)`
    /// accepts (callers skip ranges that hold nothing they want).
    #[inline(always)]
    pub fn for_each_near_point(
        &self,
        x: &SVector<f64, D>,
        pos: &[SVector<f64, D>],
        radius: f64,
        keep: impl Fn(usize, usize) -> bool,
        interact: impl FnMut(usize, &SVector<f64, D>),
    ) {
        let home = self.coords(x);
        let mut all = RangeList::new();
        for code in 0..3usize.pow(D as u32 - 1) {
            self.push_row(&mut all, &home, &row_offsets::<D>(code));
        }
        let mut list = RangeList::new();
        for range in all.iter().filter(|r| keep(r.start, r.end)) {
            list.push(*range);
        }
        self.visit_ranges_from(list, x, pos, radius, interact);
    }

    /// Call `interact(b, r)` for the neighbours b of particle `a` in its half
    /// stencil (`forward_ranges`): over all particles, every neighbour pair
    /// exactly once, and never a particle with itself.
    #[inline(always)]
    pub fn for_each_forward_neighbor(&self, a: usize, pos: &[SVector<f64, D>], radius: f64, interact: impl FnMut(usize, &SVector<f64, D>)) {
        self.visit_ranges(self.forward_ranges(a), a, pos, radius, interact);
    }

    #[inline(always)]
    fn visit_ranges(
        &self,
        ranges: RangeList,
        a: usize,
        pos: &[SVector<f64, D>],
        radius: f64,
        interact: impl FnMut(usize, &SVector<f64, D>),
    ) {
        self.visit_ranges_from(ranges, &pos[a], pos, radius, interact);
    }

    #[inline(always)]
    fn visit_ranges_from(
        &self,
        ranges: RangeList,
        xa: &SVector<f64, D>,
        pos: &[SVector<f64, D>],
        radius: f64,
        mut interact: impl FnMut(usize, &SVector<f64, D>),
    ) {
        let radius2 = radius * radius;
        let xa = *xa;
        // A batch of separations, then a bit per candidate within the radius,
        // then the visits in order: no branch on each candidate's distance
        // (about a third pass).
        let mut r = [SVector::<f64, D>::zeros(); 64];
        for range in ranges.iter() {
            for start in (range.start..range.end).step_by(64) {
                let end = (start + 64).min(range.end);
                let mut keep = 0u64;
                for (k, (r, x)) in r.iter_mut().zip(&pos[start..end]).enumerate() {
                    *r = self.separation(&xa, x);
                    keep |= ((r.norm_squared() < radius2) as u64) << k;
                }
                while keep != 0 {
                    let k = keep.trailing_zeros() as usize;
                    keep &= keep - 1;
                    interact(start + k, &r[k]);
                }
            }
        }
    }

    /// The particles of planes [first, last) along the slowest axis, a
    /// contiguous range of the sorted order.
    pub fn plane_range(&self, first: usize, last: usize) -> std::ops::Range<usize> {
        let per_plane = self.n_cells() / self.dims[D - 1];
        self.cell_start[first * per_plane] as usize..self.cell_start[last * per_plane] as usize
    }

    /// Number of cell planes along the slowest axis, and whether it is periodic.
    pub fn planes(&self) -> (usize, bool) {
        (self.dims[D - 1], self.periodic[D - 1])
    }

    #[inline(always)]
    fn push(&self, list: &mut RangeList, first: &[usize; D], last: &[usize; D]) {
        let start = self.cell_start[self.linear(first)] as usize;
        let end = self.cell_start[self.linear(last) + 1] as usize;
        if end > start {
            list.push(CandidateRange { start, end });
        }
    }
}

/// The offsets (-1, 0, +1) along axes 1..D of row `code` of the 3^(D-1)
/// rows around a cell (base 3, axis 1 fastest); offsets[0] is unused.
#[inline]
fn row_offsets<const D: usize>(code: usize) -> [isize; D] {
    let mut offsets = [0isize; D];
    let mut code = code;
    for o in offsets.iter_mut().skip(1) {
        *o = (code % 3) as isize - 1;
        code /= 3;
    }
    offsets
}

/// At most 3^(D-1) rows, each split in up to 3 ranges by a periodic x axis.
const MAX_RANGES: usize = 27;

/// A fixed-capacity list of candidate ranges (no allocation).
#[derive(Clone, Copy, Debug)]
pub struct RangeList {
    items: [CandidateRange; MAX_RANGES],
    len: usize,
}

impl RangeList {
    fn new() -> Self {
        RangeList { items: [CandidateRange { start: 0, end: 0 }; MAX_RANGES], len: 0 }
    }

    #[inline]
    fn push(&mut self, range: CandidateRange) {
        self.items[self.len] = range;
        self.len += 1;
    }

    #[inline]
    pub fn iter(&self) -> impl Iterator<Item = &CandidateRange> {
        self.items[..self.len].iter()
    }
}

/// Apply the permutation `order` in place: values[k] <- values[order[k]].
/// Follows each cycle of the permutation (k, order[k], order[order[k]], ...),
/// so it needs no copy of the array, only a flag per element (`done`, one
/// bit each, reused between calls). Between rebuilds particles move little,
/// so the cycles are short and local. Sequential: callers run several at once.
pub fn permute<T: Copy>(values: &mut [T], order: &[u32], done: &mut Vec<u64>) {
    let n = values.len();
    done.clear();
    done.resize(n.div_ceil(64), 0);
    for start in 0..n {
        if done[start / 64] >> (start % 64) & 1 == 1 {
            continue;
        }
        let first = values[start];
        let mut k = start;
        loop {
            done[k / 64] |= 1 << (k % 64);
            let next = order[k] as usize;
            if next == start {
                values[k] = first;
                break;
            }
            values[k] = values[next];
            k = next;
        }
    }
}

/// All pairs (i, j), i < j, with |x_i - x_j| < support, in the caller's
/// indices, sorted. The reference implementation for tests and for Python.
pub fn neighbor_pairs<const D: usize>(
    positions: &[SVector<f64, D>],
    support: f64,
    lo: SVector<f64, D>,
    hi: SVector<f64, D>,
    periodic: [bool; D],
) -> Result<Vec<(u32, u32)>, SimError> {
    let mut grid = CellGrid::new(lo, hi, support, periodic)?;
    let mut order = Vec::new();
    grid.sort(positions, &mut order);
    let sorted: Vec<SVector<f64, D>> = order.iter().map(|&i| positions[i as usize]).collect();
    let mut pairs: Vec<(u32, u32)> = (0..sorted.len())
        .into_par_iter()
        .flat_map_iter(|a| {
            let mut found = Vec::new();
            grid.for_each_neighbor(a, &sorted, support, |b, _| {
                let (i, j) = (order[a], order[b]);
                if i < j {
                    found.push((i, j));
                }
            });
            found
        })
        .collect();
    pairs.sort_unstable();
    pairs.dedup();
    Ok(pairs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    /// A small deterministic generator, so the test needs no extra crate.
    struct Lcg(u64);
    impl Lcg {
        fn uniform(&mut self) -> f64 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    fn brute_force<const D: usize>(x: &[SVector<f64, D>], support: f64, lengths: Option<SVector<f64, D>>) -> Vec<(u32, u32)> {
        let mut pairs = Vec::new();
        for i in 0..x.len() {
            for j in i + 1..x.len() {
                let mut r = x[i] - x[j];
                if let Some(l) = lengths {
                    for d in 0..D {
                        r[d] -= l[d] * (r[d] / l[d]).round();
                    }
                }
                if r.norm_squared() < support * support {
                    pairs.push((i as u32, j as u32));
                }
            }
        }
        pairs
    }

    #[test]
    fn matches_brute_force_with_pairs_on_the_radius() {
        let support = 0.25; // exactly representable, so "on the radius" is exact
        let mut rng = Lcg(7);
        let mut x: Vec<Vector2<f64>> = (0..1500).map(|_| Vector2::new(rng.uniform() * 3.0, rng.uniform() * 2.0)).collect();
        // Pairs just inside, exactly on and just outside the radius.
        x.push(Vector2::new(1.0, 1.0));
        x.push(Vector2::new(1.25, 1.0)); // on: excluded
        x.push(Vector2::new(0.5, 0.5));
        x.push(Vector2::new(0.5, 0.75 - 1e-12)); // inside
        x.push(Vector2::new(2.0, 0.25));
        x.push(Vector2::new(2.0 + 0.25 + 1e-12, 0.25)); // outside
        let found = neighbor_pairs(&x, support, Vector2::zeros(), Vector2::new(3.0, 2.0), [false, false]).unwrap();
        let expected = brute_force(&x, support, None);
        assert_eq!(found, expected);
        let n = x.len() as u32;
        assert!(!found.contains(&(n - 6, n - 5)), "a pair exactly on the radius is not a neighbour");
        assert!(found.contains(&(n - 4, n - 3)));
        assert!(!found.contains(&(n - 2, n - 1)));
    }

    #[test]
    fn matches_brute_force_periodic_3d() {
        let support = 0.3;
        let mut rng = Lcg(11);
        let l = SVector::<f64, 3>::new(1.2, 1.0, 1.5);
        let x: Vec<SVector<f64, 3>> =
            (0..800).map(|_| SVector::<f64, 3>::new(rng.uniform() * l[0], rng.uniform() * l[1], rng.uniform() * l[2])).collect();
        let found = neighbor_pairs(&x, support, SVector::zeros(), l, [true, true, true]).unwrap();
        assert_eq!(found, brute_force(&x, support, Some(l)));
    }

    /// The pairs of the half stencils, in input indices, duplicates kept.
    fn forward_pairs<const D: usize>(
        x: &[SVector<f64, D>],
        support: f64,
        hi: SVector<f64, D>,
        periodic: [bool; D],
        slowest: usize,
    ) -> Vec<(u32, u32)> {
        let mut grid = CellGrid::with_slowest_axis(SVector::zeros(), hi, support, periodic, slowest).unwrap();
        let mut order = Vec::new();
        grid.sort(x, &mut order);
        let sorted: Vec<SVector<f64, D>> = order.iter().map(|&i| x[i as usize]).collect();
        let mut pairs = Vec::new();
        for a in 0..sorted.len() {
            grid.for_each_forward_neighbor(a, &sorted, support, |b, _| {
                let (i, j) = (order[a], order[b]);
                pairs.push((i.min(j), i.max(j)));
            });
        }
        pairs.sort_unstable();
        pairs
    }

    #[test]
    fn half_stencils_hold_every_pair_exactly_once() {
        let mut rng = Lcg(5);
        let x: Vec<Vector2<f64>> = (0..1500).map(|_| Vector2::new(rng.uniform() * 3.0, rng.uniform() * 2.0)).collect();
        let hi = Vector2::new(3.0, 2.0);
        // Exactly three cells along the periodic axes: the rows before and after are distinct.
        let l = SVector::<f64, 3>::new(0.9, 1.0, 0.93);
        let y: Vec<SVector<f64, 3>> =
            (0..600).map(|_| SVector::<f64, 3>::new(rng.uniform() * l[0], rng.uniform() * l[1], rng.uniform() * l[2])).collect();
        for slowest in 0..2 {
            assert_eq!(forward_pairs(&x, 0.25, hi, [false, false], slowest), brute_force(&x, 0.25, None), "slowest axis {slowest}");
            assert_eq!(forward_pairs(&x, 0.25, hi, [true, true], slowest), brute_force(&x, 0.25, Some(hi)), "slowest axis {slowest}");
            assert_eq!(
                forward_pairs(&x, 0.25, hi, [true, false], slowest),
                brute_force_mixed(&x, 0.25, hi, [true, false]),
                "slowest axis {slowest}"
            );
        }
        for slowest in 0..3 {
            assert_eq!(
                forward_pairs(&y, 0.3, l, [true, false, true], slowest),
                brute_force_mixed(&y, 0.3, l, [true, false, true]),
                "slowest axis {slowest}"
            );
            assert_eq!(forward_pairs(&y, 0.3, l, [false, false, false], slowest), brute_force(&y, 0.3, None), "slowest axis {slowest}");
        }
    }

    fn brute_force_mixed<const D: usize>(x: &[SVector<f64, D>], support: f64, l: SVector<f64, D>, periodic: [bool; D]) -> Vec<(u32, u32)> {
        let mut pairs = Vec::new();
        for i in 0..x.len() {
            for j in i + 1..x.len() {
                let mut r = x[i] - x[j];
                for d in 0..D {
                    if periodic[d] {
                        r[d] -= l[d] * (r[d] / l[d]).round();
                    }
                }
                if r.norm_squared() < support * support {
                    pairs.push((i as u32, j as u32));
                }
            }
        }
        pairs
    }

    /// After the sort, every particle moves by up to d (wrapping on periodic
    /// axes): queries of radius reach - 2 d still find every pair, from the
    /// cells the particles were sorted into, at the nearest image.
    #[test]
    fn queries_stay_exact_after_moves_within_the_skin() {
        let mut rng = Lcg(3);
        let (reach, d) = (0.3, 0.04);
        let l = Vector2::new(3.0, 2.0);
        let periodic = [true, false];
        let x: Vec<Vector2<f64>> = (0..1500).map(|_| Vector2::new(rng.uniform() * l[0], 0.1 + rng.uniform() * 1.8)).collect();
        let mut grid = CellGrid::new(Vector2::zeros(), l, reach, periodic).unwrap();
        let mut order = Vec::new();
        grid.sort(&x, &mut order);
        let moved: Vec<Vector2<f64>> = order
            .iter()
            .map(|&i| {
                let angle = rng.uniform() * std::f64::consts::TAU;
                let mut y = x[i as usize] + Vector2::new(angle.cos(), angle.sin()) * (d * rng.uniform());
                y[0] = y[0].rem_euclid(l[0]);
                y
            })
            .collect();
        let radius = reach - 2.0 * d;
        let (mut full, mut half) = (Vec::new(), Vec::new());
        for a in 0..moved.len() {
            grid.for_each_neighbor(a, &moved, radius, |b, r| {
                assert!((r - grid.separation(&moved[a], &moved[b])).norm() == 0.0);
                if a < b {
                    full.push((a as u32, b as u32));
                }
            });
            grid.for_each_forward_neighbor(a, &moved, radius, |b, _| half.push((a.min(b) as u32, a.max(b) as u32)));
        }
        full.sort_unstable();
        half.sort_unstable();
        let expected = brute_force_mixed(&moved, radius, l, periodic);
        assert!(expected.iter().any(|&(i, j)| (moved[i as usize][0] - moved[j as usize][0]).abs() > 1.0), "pairs across the period");
        assert_eq!(full, expected);
        assert_eq!(half, expected, "the half stencils hold every pair once");
    }

    /// The particles within r of each point, by brute force over every
    /// particle (nearest image on the periodic axes).
    fn brute_force_near<const D: usize>(
        x: &[SVector<f64, D>],
        point: &SVector<f64, D>,
        radius: f64,
        l: SVector<f64, D>,
        periodic: [bool; D],
    ) -> Vec<usize> {
        (0..x.len())
            .filter(|&b| {
                let mut r = x[b] - point;
                for d in 0..D {
                    if periodic[d] {
                        r[d] -= l[d] * (r[d] / l[d]).round();
                    }
                }
                r.norm_squared() < radius * radius
            })
            .collect()
    }

    /// Point queries against brute force: points inside the domain, on its
    /// border, outside it (beyond a periodic axis: the image inside counts),
    /// after the particles moved by up to d since the sort, in 2D and 3D.
    fn check_point_queries<const D: usize>(l: SVector<f64, D>, periodic: [bool; D], n: usize, seed: u64) {
        let mut rng = Lcg(seed);
        let (reach, d) = (0.3, 0.04);
        let x: Vec<SVector<f64, D>> = (0..n).map(|_| SVector::<f64, D>::from_fn(|k, _| rng.uniform() * l[k])).collect();
        let mut grid = CellGrid::new(SVector::zeros(), l, reach, periodic).unwrap();
        let mut order = Vec::new();
        grid.sort(&x, &mut order);
        let moved: Vec<SVector<f64, D>> = order
            .iter()
            .map(|&i| {
                let mut y = x[i as usize] + SVector::<f64, D>::from_fn(|_, _| (2.0 * rng.uniform() - 1.0) * d / (D as f64).sqrt());
                for k in 0..D {
                    if periodic[k] {
                        y[k] = y[k].rem_euclid(l[k]);
                    }
                }
                y
            })
            .collect();
        let radius = grid.min_cell_width() - d;
        assert!(radius > 0.2, "the test's radius is near the kernel support it stands for");
        // Random points in a box twice the domain's size, centred on it, and points on its faces.
        let mut points: Vec<SVector<f64, D>> =
            (0..300).map(|_| SVector::<f64, D>::from_fn(|k, _| (2.0 * rng.uniform() - 0.5) * l[k])).collect();
        points.push(SVector::zeros());
        points.push(l);
        points.push(SVector::<f64, D>::from_fn(|k, _| if k == 0 { -0.5 * radius } else { 0.5 * l[k] }));
        let mut outside = 0;
        let mut found_some = 0;
        for point in &points {
            let mut found = Vec::new();
            grid.for_each_particle_near(point, &moved, radius, |b, r| {
                let mut image = moved[b] - point;
                for k in 0..D {
                    if periodic[k] {
                        image[k] -= l[k] * (image[k] / l[k]).round();
                    }
                }
                assert!((r - image).norm() < 1e-12, "r is x_b - x at the nearest image");
                found.push(b);
            });
            found.sort_unstable();
            assert_eq!(found, brute_force_near(&moved, point, radius, l, periodic), "point {point:?}");
            outside += (0..D).any(|k| point[k] < 0.0 || point[k] > l[k]) as usize;
            found_some += !found.is_empty() as usize;
        }
        assert!(
            outside > 100 && found_some > 50,
            "the points probe the inside and the outside ({outside} outside, {found_some} with neighbours)"
        );
    }

    #[test]
    fn point_queries_match_brute_force_2d() {
        check_point_queries(Vector2::new(3.0, 2.0), [false, false], 1500, 21);
        check_point_queries(Vector2::new(3.0, 2.0), [true, false], 1500, 22);
        check_point_queries(Vector2::new(0.9, 1.0), [true, true], 600, 23);
    }

    #[test]
    fn point_queries_match_brute_force_3d() {
        let l = SVector::<f64, 3>::new(1.2, 1.0, 1.5);
        check_point_queries(l, [false, false, false], 1500, 31);
        check_point_queries(l, [true, false, true], 1500, 32);
        check_point_queries(SVector::<f64, 3>::new(0.9, 1.0, 0.93), [true, true, true], 800, 33);
    }

    #[test]
    fn permuting_in_place_matches_a_gather() {
        let mut rng = Lcg(17);
        for n in [0usize, 1, 2, 63, 64, 65, 1000] {
            // A random permutation (Fisher-Yates), with some fixed points.
            let mut order: Vec<u32> = (0..n as u32).collect();
            for i in (1..n).rev() {
                if rng.uniform() < 0.8 {
                    order.swap(i, (rng.uniform() * (i + 1) as f64) as usize);
                }
            }
            let values: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();
            let expected: Vec<f64> = order.iter().map(|&i| values[i as usize]).collect();
            let (mut permuted, mut done) = (values.clone(), Vec::new());
            permute(&mut permuted, &order, &mut done);
            assert_eq!(permuted, expected, "n = {n}");
        }
    }

    #[test]
    fn rejects_a_periodic_axis_shorter_than_three_supports() {
        let err = CellGrid::<2>::new(Vector2::zeros(), Vector2::new(0.5, 2.0), 0.25, [true, false]).unwrap_err();
        assert!(err.to_string().contains("periodic"));
    }
}
