//! A minimal complex number for space vectors (αβ or dq), so the crate needs no dependency and
//! every operation is plain, deterministic f64 arithmetic.
//!
//! Space-vector convention (amplitude-invariant Clarke transform): `x = x_α + j·x_β`, whose
//! magnitude is the *peak* phase value. Power and torque therefore carry the factor 3/2:
//! `P = 1.5·Re(u·conj(i))`, `T = 1.5·p·Im(conj(ψ)·i)`.

use std::ops::{Add, AddAssign, Mul, Neg, Sub};

/// `re + j·im`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Complex {
    pub(crate) re: f64,
    pub(crate) im: f64,
}

impl Complex {
    pub(crate) const ZERO: Complex = Complex { re: 0.0, im: 0.0 };
    pub(crate) const ONE: Complex = Complex { re: 1.0, im: 0.0 };

    pub(crate) const fn new(re: f64, im: f64) -> Complex {
        Complex { re, im }
    }

    pub(crate) fn conj(self) -> Complex {
        Complex::new(self.re, -self.im)
    }

    pub(crate) fn norm_sqr(self) -> f64 {
        self.re * self.re + self.im * self.im
    }

    pub(crate) fn abs(self) -> f64 {
        self.norm_sqr().sqrt()
    }

    pub(crate) fn scale(self, k: f64) -> Complex {
        Complex::new(self.re * k, self.im * k)
    }

    /// `self / d` for a non-zero `d` (callers guarantee it: the divisors are `1 + h·(…)`
    /// terms with a positive real part).
    pub(crate) fn div(self, d: Complex) -> Complex {
        let inv = 1.0 / d.norm_sqr();
        Complex::new(
            (self.re * d.re + self.im * d.im) * inv,
            (self.im * d.re - self.re * d.im) * inv,
        )
    }

    /// Unit vector in the direction of `self`, or `fallback` if `self` is (nearly) zero.
    pub(crate) fn unit_or(self, fallback: Complex) -> Complex {
        let m = self.abs();
        if m > 1e-12 && m.is_finite() {
            self.scale(1.0 / m)
        } else {
            fallback
        }
    }

    pub(crate) fn is_finite(self) -> bool {
        self.re.is_finite() && self.im.is_finite()
    }
}

impl Add for Complex {
    type Output = Complex;
    fn add(self, o: Complex) -> Complex {
        Complex::new(self.re + o.re, self.im + o.im)
    }
}

impl AddAssign for Complex {
    fn add_assign(&mut self, o: Complex) {
        self.re += o.re;
        self.im += o.im;
    }
}

impl Sub for Complex {
    type Output = Complex;
    fn sub(self, o: Complex) -> Complex {
        Complex::new(self.re - o.re, self.im - o.im)
    }
}

impl Neg for Complex {
    type Output = Complex;
    fn neg(self) -> Complex {
        Complex::new(-self.re, -self.im)
    }
}

impl Mul for Complex {
    type Output = Complex;
    fn mul(self, o: Complex) -> Complex {
        Complex::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arithmetic() {
        let a = Complex::new(1.0, 2.0);
        let b = Complex::new(-3.0, 0.5);
        let p = a * b;
        assert_eq!(p, Complex::new(-4.0, -5.5));
        let q = p.div(b);
        assert!((q.re - 1.0).abs() < 1e-15 && (q.im - 2.0).abs() < 1e-15);
        assert_eq!((a * a.conj()).im, 0.0);
        assert_eq!(Complex::ZERO.unit_or(Complex::ONE), Complex::ONE);
    }
}
