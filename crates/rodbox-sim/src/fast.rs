//! The vectorised pair kernel of the built-in linear law without rolling resistance
//! ([`fast_pairs`]), and its lane types: `wide::f64x4` (four pairs, one AVX2 register) and
//! [`X2`], two of them side by side (eight pairs). The law is written once, generic over
//! [`Lane`]. The main loop runs eight pairs per iteration in `X2`: every operation is issued
//! for both halves back to back, so two independent groups of four pairs are in flight and the
//! square root and division of one overlap the other's arithmetic (with one group the kernel
//! waits on their latency). Each lane sees the same IEEE operations in the same order with
//! either type, so the bits are the same, and the same as the generic kernel's.

use rodbox_contact::LinearKernel as FastLinear;
use rodbox_core::Real;
use std::ops::{Add, BitAnd, BitXor, Div, Mul, Sub};
use wide::{f64x4, CmpGt, CmpLt};

/// What the pair law needs of a lane type (comparisons give all-ones / all-zeros masks).
pub(crate) trait Lane:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + BitAnd<Output = Self>
    + BitXor<Output = Self>
{
    /// Every lane `v`.
    fn splat(v: Real) -> Self;
    /// Lane-wise square root.
    fn sqrt(self) -> Self;
    /// Lane-wise magnitude.
    fn abs(self) -> Self;
    /// The magnitude of `self` with the sign of `sign`.
    fn copysign(self, sign: Self) -> Self;
    /// Mask of `self < o`.
    fn lt(self, o: Self) -> Self;
    /// Mask of `self > o`.
    fn gt(self, o: Self) -> Self;
    /// `t` where the mask `self` is set, else `f`.
    fn select(self, t: Self, f: Self) -> Self;
}

impl Lane for f64x4 {
    #[inline(always)]
    fn splat(v: Real) -> Self {
        f64x4::splat(v)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64x4::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64x4::abs(self)
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        f64x4::copysign(self, sign)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Self {
        self.cmp_lt(o)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Self {
        self.cmp_gt(o)
    }
    #[inline(always)]
    fn select(self, t: Self, f: Self) -> Self {
        self.blend(t, f)
    }
}

/// Eight lanes as two `f64x4` halves, each operation done on both halves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct X2(pub f64x4, pub f64x4);

macro_rules! x2_binop {
    ($tr:ident, $f:ident) => {
        impl $tr for X2 {
            type Output = X2;
            #[inline(always)]
            fn $f(self, o: X2) -> X2 {
                X2(self.0.$f(o.0), self.1.$f(o.1))
            }
        }
    };
}
x2_binop!(Add, add);
x2_binop!(Sub, sub);
x2_binop!(Mul, mul);
x2_binop!(Div, div);
x2_binop!(BitAnd, bitand);
x2_binop!(BitXor, bitxor);

impl Lane for X2 {
    #[inline(always)]
    fn splat(v: Real) -> Self {
        X2(f64x4::splat(v), f64x4::splat(v))
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        X2(self.0.sqrt(), self.1.sqrt())
    }
    #[inline(always)]
    fn abs(self) -> Self {
        X2(self.0.abs(), self.1.abs())
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        X2(self.0.copysign(sign.0), self.1.copysign(sign.1))
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Self {
        X2(self.0.cmp_lt(o.0), self.1.cmp_lt(o.1))
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Self {
        X2(self.0.cmp_gt(o.0), self.1.cmp_gt(o.1))
    }
    #[inline(always)]
    fn select(self, t: Self, f: Self) -> Self {
        X2(self.0.blend(t.0, f.0), self.1.blend(t.1, f.1))
    }
}

/// The constant per-pair inputs of [`fast_pairs`] (set at each list build): particle indices,
/// damping coefficients, radii.
pub(crate) struct PairData<'a> {
    pub i: &'a [u32],
    pub j: &'a [u32],
    pub cn: &'a [Real],
    pub ct: &'a [Real],
    pub ri: &'a [Real],
    pub rj: &'a [Real],
}

/// The pair kernel for the built-in linear law without rolling resistance: eight pairs per
/// iteration in [`X2`] lanes, the last 0-7 in `f64x4` lanes (padded). Each pair loads the packed
/// rows `st[i]`, `st[j]` (`[x, y, vx, vy]`, one 32-byte load each) and `ω·r` of both, and
/// subtracts the rows; each group of four differences is transposed into lanes (shuffles) and
/// the law runs branch-free on the lanes (contact or not is a select). There are no gathers: on CPUs where gathers are slow (microcoded on AMD
/// Zen, microcode-mitigated on Intel Skylake to Ice Lake) plain loads and shuffles are several
/// times faster. Indices are clamped with `min(n - 1)` (a no-op for valid lists) so that the
/// bounds checks fold away without `unsafe`. The same operations in the same order as
/// `ContactLaw::force` with `s = 1` and no rolling slot (no FMA contraction, no reassociation),
/// so bitwise the same results as the generic kernel (`generic_pairs`) with `ContactLaw`.
pub(crate) fn fast_pairs(
    f: &FastLinear,
    st: &[[Real; 4]],
    wr: &[Real],
    d: PairData<'_>,
    dt: Real,
    hfs: &mut [Real],
    sf: &mut [[Real; 4]],
) {
    let m = hfs.len();
    let n = st.len();
    if m == 0 || n == 0 {
        return;
    }
    let d = PairData { i: &d.i[..m], j: &d.j[..m], cn: &d.cn[..m], ct: &d.ct[..m], ri: &d.ri[..m], rj: &d.rj[..m] };
    let sf = &mut sf[..m];
    let (m8, m4) = (m / 8 * 8, m / 4 * 4);
    let k8 = LaneConsts::<X2>::new(f, dt);
    for c0 in (0..m8).step_by(8) {
        let (a, b) = (gather4(st, wr, &d, hfs, run4(c0)), gather4(st, wr, &d, hfs, run4(c0 + 4)));
        let (h, rec) = linear_lanes(&k8, pair_up(a, b));
        store4(hfs, sf, c0, h.0, [rec[0].0, rec[1].0, rec[2].0, rec[3].0]);
        store4(hfs, sf, c0 + 4, h.1, [rec[0].1, rec[1].1, rec[2].1, rec[3].1]);
    }
    let k4 = LaneConsts::<f64x4>::new(f, dt);
    if m8 < m4 {
        let (h, rec) = linear_lanes(&k4, gather4(st, wr, &d, hfs, run4(m8)));
        store4(hfs, sf, m8, h, rec);
    }
    if m4 < m {
        // the last 1-3 pairs: the same lanes, padded with copies of the last pair
        let (h, rec) = linear_lanes(&k4, gather4(st, wr, &d, hfs, std::array::from_fn(|l| (m4 + l).min(m - 1))));
        let (h, rec) = (h.to_array(), transpose(rec));
        for c in m4..m {
            hfs[c] = h[c - m4];
            sf[c] = rec[c - m4].to_array();
        }
    }
}

/// The inputs of one group of pairs to [`linear_lanes`], one lane per pair.
#[derive(Clone, Copy)]
struct PairLanes<L> {
    /// Separation `x_j - x_i`.
    dx: L,
    dy: L,
    /// Relative velocity `v_j - v_i`.
    dvx: L,
    dvy: L,
    /// `w = ω_i r_i + ω_j r_j`.
    w: L,
    ri: L,
    rj: L,
    /// Normal and tangential dashpot coefficients.
    cn: L,
    ct: L,
    /// Shear force history.
    hfs: L,
}

/// Two groups of four pairs' lanes side by side, for [`X2`].
#[inline(always)]
fn pair_up(a: PairLanes<f64x4>, b: PairLanes<f64x4>) -> PairLanes<X2> {
    PairLanes {
        dx: X2(a.dx, b.dx),
        dy: X2(a.dy, b.dy),
        dvx: X2(a.dvx, b.dvx),
        dvy: X2(a.dvy, b.dvy),
        w: X2(a.w, b.w),
        ri: X2(a.ri, b.ri),
        rj: X2(a.rj, b.rj),
        cn: X2(a.cn, b.cn),
        ct: X2(a.ct, b.ct),
        hfs: X2(a.hfs, b.hfs),
    }
}

/// Loads the pairs `c` for [`linear_lanes`]: the rows of both particles (subtracted, then
/// transposed into lanes) and the per-pair columns.
#[inline(always)]
fn gather4(st: &[[Real; 4]], wr: &[Real], d: &PairData<'_>, hfs: &[Real], c: [usize; 4]) -> PairLanes<f64x4> {
    let last = st.len() - 1;
    let wr = &wr[..st.len()];
    let mut rows = [f64x4::ZERO; 4];
    let mut w = [0.0; 4];
    for l in 0..4 {
        let i = (d.i[c[l]] as usize).min(last);
        let j = (d.j[c[l]] as usize).min(last);
        rows[l] = f64x4::from(st[j]) - f64x4::from(st[i]);
        w[l] = wr[i] + wr[j];
    }
    let [dx, dy, dvx, dvy] = transpose(rows);
    let col = |a: &[Real]| f64x4::from([a[c[0]], a[c[1]], a[c[2]], a[c[3]]]);
    PairLanes {
        dx,
        dy,
        dvx,
        dvy,
        w: f64x4::from(w),
        ri: col(d.ri),
        rj: col(d.rj),
        cn: col(d.cn),
        ct: col(d.ct),
        hfs: col(hfs),
    }
}

/// The four pair indices from `c0`.
#[inline(always)]
fn run4(c0: usize) -> [usize; 4] {
    [c0, c0 + 1, c0 + 2, c0 + 3]
}

/// Writes four pairs' new history and records from `c0` (all four must exist).
#[inline(always)]
fn store4(hfs: &mut [Real], sf: &mut [[Real; 4]], c0: usize, h: f64x4, rec: [f64x4; 4]) {
    hfs[c0..c0 + 4].copy_from_slice(&h.to_array());
    sf[c0..c0 + 4].copy_from_slice(&transpose(rec).map(|v| v.to_array()));
}

/// `-v` as the scalar code has it (a sign flip; `wide`'s `Neg` is `0 - v`, which differs at
/// zero).
#[inline(always)]
fn neg<L: Lane>(v: L) -> L {
    v ^ L::splat(-0.0)
}

/// 4 x 4 transpose: rows to columns.
#[inline(always)]
fn transpose(r: [f64x4; 4]) -> [f64x4; 4] {
    let a = r.map(|v| v.to_array());
    [0, 1, 2, 3].map(|c| f64x4::from([a[0][c], a[1][c], a[2][c], a[3][c]]))
}

/// The constants of [`FastLinear`] splatted into lanes, once per kernel call.
struct LaneConsts<L> {
    kn: L,
    ks_dt: (L, L),
    mu: L,
    f0: L,
    cap_total: L,
}

impl<L: Lane> LaneConsts<L> {
    fn new(f: &FastLinear, dt: Real) -> Self {
        let s = L::splat;
        LaneConsts { kn: s(f.kn), ks_dt: (s(f.ks), s(dt)), mu: s(f.mu), f0: s(f.f0), cap_total: s(f.cap_total) }
    }
}

/// A group of pairs of [`fast_pairs`]: from their lanes, the new history and the force records
/// as the columns `[fx, fy, t_i, t_j]` (zeros when apart). Each line is the scalar law's line,
/// in the same order.
#[inline(always)]
fn linear_lanes<L: Lane>(k: &LaneConsts<L>, g: PairLanes<L>) -> (L, [L; 4]) {
    let PairLanes { dx, dy, dvx, dvy, w, ri, rj, cn, ct, hfs } = g;
    let zero = L::splat(0.0);
    let d2 = dx * dx + dy * dy;
    let rs = ri + rj;
    let d = d2.sqrt();
    let inv = L::splat(1.0) / d;
    let (nx, ny) = (dx * inv, dy * inv);
    let (tx, ty) = (neg(ny), nx);
    let overlap = rs - d;
    let touch = d2.lt(rs * rs) & overlap.gt(zero);
    let vn = dvx * nx + dvy * ny;
    let vt = dvx * tx + dvy * ty - w;
    let fe = k.kn * overlap;
    let fd = neg(cn) * vn;
    let fnorm = fe + fd - k.f0;
    let cap = k.mu * ((fe + k.cap_total * fd).abs() + k.f0);
    let (ks, dt) = k.ks_dt;
    let fs0 = hfs - ks * vt * dt;
    let ft0 = fs0 - ct * vt;
    let slip = ft0.abs().gt(cap);
    let ft = slip.select(cap.copysign(ft0), ft0);
    let fs = slip.select(ft + ct * vt, fs0);
    let ax = fnorm * nx + ft * tx;
    let ay = fnorm * ny + ft * ty;
    let ti = neg(ri) * ft - zero;
    let tj = neg(rj) * ft + zero;
    (touch.select(fs, zero), [ax, ay, ti, tj].map(|v| touch.select(v, zero)))
}
