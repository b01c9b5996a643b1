//! Neighbour search: a uniform cell grid, and the naive O(N²) oracle it is tested against.
//!
//! Both return the same thing, by construction of the same predicate: every pair `(i, j)` with
//! `i < j` whose centre distance satisfies `d² <= (r_i + r_j + skin)²`, sorted by `(i, j)`. The
//! sorted order is what makes the solver's contact history merge and its force gather
//! deterministic.

use crate::Real;

/// Candidate pairs in compressed-row form: the partners `j > i` of particle `i` are
/// `j[start[i]..start[i + 1]]`, ascending.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PairList {
    /// Row starts, `len = n + 1`.
    pub start: Vec<u32>,
    /// First particle of each pair (redundant with `start`, kept for the pair loops).
    pub i: Vec<u32>,
    /// Second particle of each pair.
    pub j: Vec<u32>,
}

impl PairList {
    /// Number of pairs.
    pub fn len(&self) -> usize {
        self.i.len()
    }
    /// True when there are no pairs.
    pub fn is_empty(&self) -> bool {
        self.i.is_empty()
    }
    /// The pairs as tuples.
    pub fn to_vec(&self) -> Vec<(u32, u32)> {
        self.i.iter().copied().zip(self.j.iter().copied()).collect()
    }
}

#[inline(always)]
fn is_candidate(x: &[Real], y: &[Real], r: &[Real], skin: Real, i: usize, j: usize) -> bool {
    let dx = x[j] - x[i];
    let dy = y[j] - y[i];
    let cut = r[i] + r[j] + skin;
    dx * dx + dy * dy <= cut * cut
}

/// All candidate pairs by brute force, O(N²). Only for tests: the oracle of [`CellGrid`].
pub fn naive_pairs(x: &[Real], y: &[Real], r: &[Real], skin: Real) -> Vec<(u32, u32)> {
    let n = x.len();
    let mut out = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            if is_candidate(x, y, r, skin, i, j) {
                out.push((i as u32, j as u32));
            }
        }
    }
    out
}

/// A reusable uniform cell grid (no allocation once warmed up).
#[derive(Debug, Clone, Default)]
pub struct CellGrid {
    cell_start: Vec<u32>,
    cell_items: Vec<u32>,
    cell_of: Vec<u32>,
    scratch: Vec<u32>,
}

impl CellGrid {
    /// A new, empty grid.
    pub fn new() -> Self {
        Self::default()
    }

    /// Fills `out` with every candidate pair (see the module docs). Non-finite positions are a
    /// programmer error upstream (the solver stops on NaN before rebuilding).
    pub fn build(&mut self, x: &[Real], y: &[Real], r: &[Real], skin: Real, out: &mut PairList) {
        let n = x.len();
        out.start.clear();
        out.i.clear();
        out.j.clear();
        out.start.reserve(n + 1);
        if n == 0 {
            out.start.push(0);
            return;
        }
        let (mut xmin, mut xmax, mut ymin, mut ymax, mut rmax) =
            (Real::INFINITY, Real::NEG_INFINITY, Real::INFINITY, Real::NEG_INFINITY, 0.0_f64);
        for k in 0..n {
            xmin = xmin.min(x[k]);
            xmax = xmax.max(x[k]);
            ymin = ymin.min(y[k]);
            ymax = ymax.max(y[k]);
            rmax = rmax.max(r[k]);
        }
        // Any candidate pair is at most 2 rmax + skin apart, so neighbours lie in adjacent cells.
        let mut cell = (2.0 * rmax + skin).max(1e-12);
        let (w, h) = (xmax - xmin, ymax - ymin);
        // Keep the grid at most ~4 cells per particle even if a few particles fly far away.
        while (w / cell + 1.0) * (h / cell + 1.0) > 4.0 * n as Real + 16.0 {
            cell *= 2.0;
        }
        let nx = (w / cell) as usize + 1;
        let ny = (h / cell) as usize + 1;
        let ncell = nx * ny;
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
        self.cell_of.clear();
        for k in 0..n {
            let cx = (((x[k] - xmin) / cell) as usize).min(nx - 1);
            let cy = (((y[k] - ymin) / cell) as usize).min(ny - 1);
            let c = cy * nx + cx;
            self.cell_of.push(c as u32);
            self.cell_start[c + 1] += 1;
        }
        for c in 0..ncell {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.cell_items.clear();
        self.cell_items.resize(n, 0);
        self.scratch.clear();
        self.scratch.extend_from_slice(&self.cell_start[..ncell]);
        for k in 0..n {
            let c = self.cell_of[k] as usize;
            self.cell_items[self.scratch[c] as usize] = k as u32;
            self.scratch[c] += 1;
        }
        // Items inside a cell are in ascending particle order (counting sort is stable).
        out.start.push(0);
        let mut row: Vec<u32> = std::mem::take(&mut self.scratch);
        for i in 0..n {
            row.clear();
            let c = self.cell_of[i] as usize;
            let (cx, cy) = (c % nx, c / nx);
            for yy in cy.saturating_sub(1)..=(cy + 1).min(ny - 1) {
                for xx in cx.saturating_sub(1)..=(cx + 1).min(nx - 1) {
                    let cc = yy * nx + xx;
                    for &j in &self.cell_items[self.cell_start[cc] as usize..self.cell_start[cc + 1] as usize] {
                        if (j as usize) > i && is_candidate(x, y, r, skin, i, j as usize) {
                            row.push(j);
                        }
                    }
                }
            }
            row.sort_unstable();
            for &j in row.iter() {
                out.i.push(i as u32);
                out.j.push(j);
            }
            out.start.push(out.i.len() as u32);
        }
        self.scratch = row;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn check(x: &[Real], y: &[Real], r: &[Real], skin: Real) {
        let mut g = CellGrid::new();
        let mut pl = PairList::default();
        g.build(x, y, r, skin, &mut pl);
        assert_eq!(pl.to_vec(), naive_pairs(x, y, r, skin));
        assert_eq!(pl.start.len(), x.len() + 1);
    }

    #[test]
    fn grid_equals_oracle_at_threshold_gaps() {
        // Pairs placed at 0.9999, 1.0 and 1.0001 times the candidate distance, in many directions.
        let (r, skin) = (0.003, 0.0006);
        let cut = 2.0 * r + skin;
        for factor in [0.9999, 1.0, 1.0001] {
            let mut x = vec![];
            let mut y = vec![];
            for k in 0..24 {
                let a = k as Real * 0.2618;
                let (cx, cy) = ((k % 6) as Real * 0.05, (k / 6) as Real * 0.05);
                x.push(cx);
                y.push(cy);
                x.push(cx + factor * cut * a.cos());
                y.push(cy + factor * cut * a.sin());
            }
            let rr = vec![r; x.len()];
            check(&x, &y, &rr, skin);
            let n = naive_pairs(&x, &y, &rr, skin).len();
            if factor < 1.0 {
                assert_eq!(n, 24, "all pairs inside at factor {factor}");
            } else if factor > 1.0 {
                assert_eq!(n, 0, "no pair at factor {factor}");
            }
        }
    }

    #[test]
    fn grid_equals_oracle_random_polydisperse() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        for trial in 0..20 {
            let n = 50 + trial * 37;
            let x: Vec<Real> = (0..n).map(|_| rng.gen_range(0.0..0.3)).collect();
            let y: Vec<Real> = (0..n).map(|_| rng.gen_range(0.0..0.2)).collect();
            let r: Vec<Real> = (0..n).map(|_| rng.gen_range(0.002..0.006)).collect();
            check(&x, &y, &r, 0.001);
        }
        // a far outlier must not blow up the grid
        let mut x: Vec<Real> = (0..100).map(|k| (k % 10) as Real * 0.006).collect();
        let mut y: Vec<Real> = (0..100).map(|k| (k / 10) as Real * 0.006).collect();
        x.push(1e4);
        y.push(-1e4);
        check(&x, &y, &vec![0.003; 101], 0.0005);
        check(&[], &[], &[], 0.1);
    }
}
