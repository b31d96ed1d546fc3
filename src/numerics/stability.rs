//! Linear stability of classical RK4 on the damped oscillator x'' + c·x' + k·x = 0, the local
//! linearisation of every model here (k is the mesh stiffness in contact, 0 when separated).
//! RK4 multiplies each eigen-component by R(hλ) = 1 + z + z²/2 + z³/6 + z⁴/24 per sub-step; the
//! scheme is stable when |R(hλ)| ≤ 1 for every eigenvalue λ.

/// RK4's stability limit on the negative real axis: |R(hλ)| ≤ 1 for −2.785 ≤ hλ ≤ 0.
pub const RK4_REAL_STABILITY: f64 = 2.785;

#[derive(Clone, Copy, Debug, PartialEq)]
struct Complex {
    re: f64,
    im: f64,
}

impl Complex {
    fn mul(self, o: Complex) -> Complex {
        Complex {
            re: self.re * o.re - self.im * o.im,
            im: self.re * o.im + self.im * o.re,
        }
    }
    fn add(self, o: Complex) -> Complex {
        Complex {
            re: self.re + o.re,
            im: self.im + o.im,
        }
    }
    fn scale(self, s: f64) -> Complex {
        Complex {
            re: self.re * s,
            im: self.im * s,
        }
    }
    fn abs(self) -> f64 {
        self.re.hypot(self.im)
    }
}

/// The eigenvalues of x'' + c·x' + k·x = 0.
fn eigenvalues(c: f64, k: f64) -> [Complex; 2] {
    let discriminant = c * c - 4.0 * k;
    let root = discriminant.abs().sqrt();
    if discriminant >= 0.0 {
        [
            Complex {
                re: 0.5 * (-c - root),
                im: 0.0,
            },
            Complex {
                re: 0.5 * (-c + root),
                im: 0.0,
            },
        ]
    } else {
        let half = Complex {
            re: -0.5 * c,
            im: 0.5 * root,
        };
        [
            half,
            Complex {
                im: -half.im,
                ..half
            },
        ]
    }
}

/// |R(z)| of classical RK4.
fn amplification(z: Complex) -> f64 {
    let one = Complex { re: 1.0, im: 0.0 };
    let z2 = z.mul(z);
    let z3 = z2.mul(z);
    let z4 = z3.mul(z);
    one.add(z)
        .add(z2.scale(0.5))
        .add(z3.scale(1.0 / 6.0))
        .add(z4.scale(1.0 / 24.0))
        .abs()
}

/// Is RK4 with sub-step `h` stable on x'' + c·x' + k·x = 0? (A margin of 1e-12 keeps the
/// undamped oscillator's rounding of exactly neutral modes stable.)
pub fn rk4_stable(h: f64, c: f64, k: f64) -> bool {
    eigenvalues(c, k)
        .iter()
        .all(|&lambda| amplification(lambda.scale(h)) <= 1.0 + 1e-12)
}

/// The largest stable sub-step for x'' + c·x' + k·x = 0 with every k in `stiffnesses`
/// (bisection; relative precision 1e-6). Infinite when every step is stable (no damping and no
/// stiffness).
pub fn largest_stable_step(c: f64, stiffnesses: &[f64]) -> f64 {
    let stable = |h: f64| stiffnesses.iter().all(|&k| rk4_stable(h, c, k));
    let scale = stiffnesses
        .iter()
        .fold(c.abs(), |s, &k| s.max(k.abs().sqrt()));
    if scale == 0.0 {
        return f64::INFINITY;
    }
    // RK4's stability interval reaches |hλ| ≈ 2.83 at most.
    let (mut lo, mut hi) = (0.0, 4.0 / scale);
    while stable(hi) {
        hi *= 2.0; // can only happen through rounding; terminates as |hλ| grows
    }
    while hi - lo > 1e-6 * hi {
        let mid = 0.5 * (lo + hi);
        if stable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_classical_stability_limits() {
        // Pure damping: x' = -c x, real interval |hc| <= 2.785293563...
        let real_limit = largest_stable_step(1.0, &[0.0]);
        assert!((real_limit - 2.785293563).abs() < 1e-5, "{real_limit}");
        // Undamped oscillator: imaginary axis up to 2*sqrt(2).
        let imaginary_limit = largest_stable_step(0.0, &[1.0]);
        assert!(
            (imaginary_limit - 8f64.sqrt()).abs() < 1e-5,
            "{imaginary_limit}"
        );
        assert!(rk4_stable(2.8, 0.0, 1.0));
        assert!(!rk4_stable(2.9, 0.0, 1.0));
        assert_eq!(largest_stable_step(0.0, &[0.0]), f64::INFINITY);
    }

    #[test]
    fn the_gear_pair_default_sub_step_is_far_inside() {
        let h = std::f64::consts::TAU / 200.0;
        assert!(rk4_stable(h, 2.0 * 0.05, 1.1));
        assert!(!rk4_stable(std::f64::consts::TAU, 2.0 * 0.05, 1.1));
    }
}
