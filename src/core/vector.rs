//! Fixed-size vectors of f64 as the integrators combine them: a model's states, its guard
//! residuals, its tallies, and sets of tangent vectors, all `[f64; N]` (or arrays of them), so
//! that every loop over components has a length the compiler knows.

use std::fmt::Debug;

/// A vector that RK4 can combine.
pub trait Vector: Copy + PartialEq + Debug + Send + Sync + 'static {
    const LEN: usize;
    /// A set of `LEN` vectors of this kind: the columns of a state-transition matrix.
    type Columns: Tangents<Self>;

    fn zero() -> Self;
    /// self + s·k, component by component.
    fn along(&self, k: &Self, s: f64) -> Self;
    /// k1 + 2·(k2 + k3) + k4, component by component.
    fn rk4_sum(k1: &Self, k2: &Self, k3: &Self, k4: &Self) -> Self;
    fn as_slice(&self) -> &[f64];
    fn as_mut_slice(&mut self) -> &mut [f64];
    /// The columns of the identity matrix.
    fn identity() -> Self::Columns;

    fn from_slice(values: &[f64]) -> Self {
        let mut v = Self::zero();
        v.as_mut_slice().copy_from_slice(values);
        v
    }
}

/// A value made of a fixed number of f64s (a model's parameters, its stage coefficients, a bound
/// field): the ensemble's lockstep loop keeps one column per number across its lanes and rebuilds
/// each lane's value from them, so that every lane-wise operation reads contiguous memory.
pub trait Numbers: Copy {
    const LEN: usize;
    /// Number `i` (i < LEN).
    fn number(&self, i: usize) -> f64;
    /// The value whose number `i` is `number(i)`.
    fn from_numbers(number: impl Fn(usize) -> f64) -> Self;
}

impl<const N: usize> Vector for [f64; N] {
    const LEN: usize = N;
    type Columns = [[f64; N]; N];

    #[inline(always)]
    fn zero() -> Self {
        [0.0; N]
    }

    // Loops over a copy, not `std::array::from_fn`: its guard machinery was not inlined in the
    // ensemble's hot loop and cost half again the instructions of a sub-step.
    #[inline(always)]
    fn along(&self, k: &Self, s: f64) -> Self {
        let mut out = *self;
        for i in 0..N {
            out[i] = self[i] + s * k[i];
        }
        out
    }

    #[inline(always)]
    fn rk4_sum(k1: &Self, k2: &Self, k3: &Self, k4: &Self) -> Self {
        let mut out = *k1;
        for i in 0..N {
            out[i] = k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i];
        }
        out
    }

    fn as_slice(&self) -> &[f64] {
        self
    }

    fn as_mut_slice(&mut self) -> &mut [f64] {
        self
    }

    fn identity() -> [[f64; N]; N] {
        std::array::from_fn(|j| std::array::from_fn(|i| if i == j { 1.0 } else { 0.0 }))
    }
}

/// A set of tangent vectors integrated beside the state (`[S; 0]`: none; `[S; 1]`: the Lyapunov
/// vector; `S::Columns`: a state-transition matrix).
pub trait Tangents<S>: Copy + PartialEq + Debug + Send + Sync + 'static {
    const COUNT: usize;
    /// `COUNT` copies of `v`.
    fn filled(v: S) -> Self;
    fn map(&self, f: impl Fn(&S) -> S) -> Self;
    fn zip(&self, other: &Self, f: impl Fn(&S, &S) -> S) -> Self;
    fn zip4(a: &Self, b: &Self, c: &Self, d: &Self, f: impl Fn(&S, &S, &S, &S) -> S) -> Self;
    fn vectors(&self) -> &[S];
    fn vectors_mut(&mut self) -> &mut [S];
}

impl<S: Copy + PartialEq + Debug + Send + Sync + 'static, const T: usize> Tangents<S> for [S; T] {
    const COUNT: usize = T;

    fn filled(v: S) -> Self {
        [v; T]
    }

    #[inline(always)]
    fn map(&self, f: impl Fn(&S) -> S) -> Self {
        let mut out = *self;
        for i in 0..T {
            out[i] = f(&self[i]);
        }
        out
    }

    #[inline(always)]
    fn zip(&self, other: &Self, f: impl Fn(&S, &S) -> S) -> Self {
        let mut out = *self;
        for i in 0..T {
            out[i] = f(&self[i], &other[i]);
        }
        out
    }

    #[inline(always)]
    fn zip4(a: &Self, b: &Self, c: &Self, d: &Self, f: impl Fn(&S, &S, &S, &S) -> S) -> Self {
        let mut out = *a;
        for i in 0..T {
            out[i] = f(&a[i], &b[i], &c[i], &d[i]);
        }
        out
    }

    fn vectors(&self) -> &[S] {
        self
    }

    fn vectors_mut(&mut self) -> &mut [S] {
        self
    }
}

/// A state with its tangent vectors: what the Co-Simulation driver integrates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Flow<S, T> {
    pub y: S,
    pub tangents: T,
}

impl<S: Vector, T: Tangents<S>> Flow<S, T> {
    #[inline(always)]
    pub fn along(&self, k: &Self, s: f64) -> Self {
        Flow {
            y: self.y.along(&k.y, s),
            tangents: self.tangents.zip(&k.tangents, |t, kt| t.along(kt, s)),
        }
    }

    #[inline(always)]
    pub fn rk4_sum(k1: &Self, k2: &Self, k3: &Self, k4: &Self) -> Self {
        Flow {
            y: S::rk4_sum(&k1.y, &k2.y, &k3.y, &k4.y),
            tangents: T::zip4(
                &k1.tangents,
                &k2.tangents,
                &k3.tangents,
                &k4.tangents,
                S::rk4_sum,
            ),
        }
    }

    pub fn is_finite(&self) -> bool {
        let finite = |v: &S| v.as_slice().iter().all(|x| x.is_finite());
        finite(&self.y) && self.tangents.vectors().iter().all(finite)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_sum_weights_the_middle_stages_twice() {
        let (a, b, c, d) = ([1.0, 0.0], [0.0, 1.0], [0.0, 2.0], [4.0, 0.0]);
        assert_eq!(<[f64; 2]>::rk4_sum(&a, &b, &c, &d), [5.0, 6.0]);
        assert_eq!(a.along(&d, 0.5), [3.0, 0.0]);
        assert_eq!(<[f64; 2]>::identity(), [[1.0, 0.0], [0.0, 1.0]]);
    }
}
