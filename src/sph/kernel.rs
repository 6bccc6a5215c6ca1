//! Smoothing kernels of Müller, Charypar & Gross 2003, section 3.5.
//!
//! All three kernels have compact support `h` (they and their derivatives are zero for `r >= h`)
//! and are normalised so that `∫ W dV = 1` in 3-d:
//!
//! - [`Kernels::poly6`] (eq. 20) for density and the colour field, with its gradient and
//!   Laplacian for the surface normal and curvature (eqs. 16-19);
//! - [`Kernels::spiky_grad`] (eq. 21) for pressure: its gradient does not vanish at the centre,
//!   so close particles keep repelling;
//! - [`Kernels::viscosity_laplacian`] (eq. 22) for viscosity: its Laplacian is positive
//!   everywhere inside the support, so viscosity only ever removes relative motion.
//!
//! The normalisation constants are computed once per smoothing radius (`Kernels::new`), so each
//! evaluation is a few multiplications.

use glam::Vec3;
use std::f32::consts::PI;

/// The three kernels of the paper, precomputed for one smoothing radius `h`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kernels {
    /// Smoothing radius (support) `h` in metres.
    pub h: f32,
    h2: f32,
    /// 315 / (64 π h⁹), eq. 20.
    poly6: f32,
    /// −945 / (32 π h⁹), the gradient and Laplacian factor of poly6.
    poly6_d: f32,
    /// 15 / (π h⁶), eq. 21.
    spiky: f32,
    /// −45 / (π h⁶), gradient factor of spiky.
    spiky_grad: f32,
    /// 15 / (2 π h³), eq. 22.
    visc: f32,
    /// 45 / (π h⁶), Laplacian factor of the viscosity kernel.
    visc_lap: f32,
    /// 32 / (π h⁹), Akinci et al. 2013's cohesion spline (eq. 2).
    cohesion: f32,
}

impl Kernels {
    /// Kernels for smoothing radius `h` (metres). `h` must be positive and finite; the fluid
    /// parameters check that before any kernel is built.
    pub fn new(h: f32) -> Self {
        let h3 = h * h * h;
        let h6 = h3 * h3;
        let h9 = h6 * h3;
        Self {
            h,
            h2: h * h,
            poly6: 315.0 / (64.0 * PI * h9),
            poly6_d: -945.0 / (32.0 * PI * h9),
            spiky: 15.0 / (PI * h6),
            spiky_grad: -45.0 / (PI * h6),
            visc: 15.0 / (2.0 * PI * h3),
            visc_lap: 45.0 / (PI * h6),
            cohesion: 32.0 / (PI * h9),
        }
    }

    /// `W_poly6(r, h) = 315/(64 π h⁹) (h² − r²)³` for `r < h` (eq. 20), taking `r²`.
    #[inline(always)]
    pub fn poly6(&self, r2: f32) -> f32 {
        if r2 >= self.h2 {
            return 0.0;
        }
        self.poly6_inside(r2)
    }

    /// [`Kernels::poly6`] for `r² < h²` (a neighbour), without the support test.
    #[inline(always)]
    pub fn poly6_inside(&self, r2: f32) -> f32 {
        debug_assert!(r2 < self.h2);
        let d = self.h2 - r2;
        self.poly6 * d * d * d
    }

    /// `∇W_poly6 = −945/(32 π h⁹) r (h² − r²)²`, with `r = x_i − x_j`.
    #[inline(always)]
    pub fn poly6_grad(&self, r: Vec3) -> Vec3 {
        r * self.poly6_grad_factor(r.length_squared())
    }

    /// The factor `−945/(32 π h⁹) (h² − r²)²` with `∇W_poly6 = r × factor`, taking `r²`.
    #[inline(always)]
    pub fn poly6_grad_factor(&self, r2: f32) -> f32 {
        if r2 >= self.h2 {
            return 0.0;
        }
        let d = self.h2 - r2;
        self.poly6_d * d * d
    }

    /// `∇²W_poly6 = −945/(32 π h⁹) (h² − r²)(3h² − 7r²)`, taking `r²`.
    #[inline(always)]
    pub fn poly6_laplacian(&self, r2: f32) -> f32 {
        if r2 >= self.h2 {
            return 0.0;
        }
        self.poly6_d * (self.h2 - r2) * (3.0 * self.h2 - 7.0 * r2)
    }

    /// `W_spiky(r, h) = 15/(π h⁶) (h − r)³` for `r < h` (eq. 21), taking `|r|`.
    #[inline(always)]
    pub fn spiky(&self, r: f32) -> f32 {
        if r >= self.h {
            return 0.0;
        }
        let d = self.h - r;
        self.spiky * d * d * d
    }

    /// `∇W_spiky = −45/(π h⁶) (h − r)² r/|r|`, with `r = x_i − x_j`.
    ///
    /// At `r = 0` the direction is undefined: this returns zero there (never NaN). The force
    /// pass gives coincident particles a deterministic, antisymmetric direction instead (see
    /// [`Kernels::spiky_grad_magnitude`]).
    #[inline(always)]
    pub fn spiky_grad(&self, r: Vec3) -> Vec3 {
        let len = r.length();
        if len >= self.h || len <= f32::MIN_POSITIVE {
            return Vec3::ZERO;
        }
        r * (self.spiky_grad_magnitude(len) / len)
    }

    /// The signed radial factor `−45/(π h⁶) (h − r)²` of [`Kernels::spiky_grad`], taking `|r|`;
    /// finite at `r = 0`.
    #[inline(always)]
    pub fn spiky_grad_magnitude(&self, r: f32) -> f32 {
        if r >= self.h {
            return 0.0;
        }
        let d = self.h - r;
        self.spiky_grad * d * d
    }

    /// `W_visc(r, h) = 15/(2π h³) (−r³/(2h³) + r²/h² + h/(2r) − 1)` for `0 < r < h` (eq. 22).
    ///
    /// The kernel itself is singular at `r = 0` (it is only ever used through its Laplacian);
    /// this returns `f32::INFINITY` there, exactly as the formula does.
    pub fn viscosity(&self, r: f32) -> f32 {
        if r >= self.h {
            return 0.0;
        }
        let q = r / self.h;
        self.visc * (-0.5 * q * q * q + q * q + 0.5 / q - 1.0)
    }

    /// `∇²W_visc = 45/(π h⁶) (h − r)` for `r < h` (eq. 22), taking `|r|`; positive inside.
    #[inline(always)]
    pub fn viscosity_laplacian(&self, r: f32) -> f32 {
        if r >= self.h {
            return 0.0;
        }
        self.visc_lap * (self.h - r)
    }
}

impl Kernels {
    /// The cohesion spline of Akinci, Akinci & Teschner 2013 (eq. 2), taking `|r|`:
    /// `C(r) = 32/(π h⁹) · (h − r)³ r³` for `h/2 < r ≤ h`, `· (2 (h − r)³ r³ − h⁶/64)` for
    /// `0 < r ≤ h/2`, 0 beyond `h` (and at `r = 0`, where the force has no direction).
    /// Positive (attracting, in their force) from 0.27 h out, negative (repelling) closer in.
    #[inline(always)]
    pub fn cohesion(&self, r: f32) -> f32 {
        if r >= self.h || r <= 0.0 {
            return 0.0;
        }
        self.cohesion_inside(r)
    }

    /// [`Kernels::cohesion`] for `0 < r < h`, without the support test and branch-free (the
    /// inner piece is chosen by a select), for pair loops.
    #[inline(always)]
    pub fn cohesion_inside(&self, r: f32) -> f32 {
        let d = self.h - r;
        let c = d * d * d * r * r * r;
        let h3 = self.h2 * self.h;
        let inner = 2.0 * c - h3 * h3 / 64.0;
        self.cohesion * if 2.0 * r > self.h { c } else { inner }
    }
}

/// Integrals of poly6 over a half-space or a plane at distance `d` from the kernel's
/// centre: the contribution of a flat wall of continuum "fluid at rest" (the wall weight
/// function of Harada, Koshizuka & Kawaguchi 2007, in closed form). Each takes `d >= 0` and
/// vanishes for `d >= h`.
impl Kernels {
    /// `Φ(d) = ∫_{z > d} W_poly6 dV`: the share of the kernel's mass beyond a plane at distance
    /// `d`; ½ at `d = 0`.
    #[inline]
    pub fn poly6_half_space(&self, d: f32) -> f32 {
        if d >= self.h {
            return 0.0;
        }
        let q = d.max(0.0) / self.h;
        let q2 = q * q;
        // ∫ (1 − q²)⁴ dq = q − 4q³/3 + 6q⁵/5 − 4q⁷/7 + q⁹/9, times 315/256.
        let f = q * (1.0 + q2 * (-4.0 / 3.0 + q2 * (6.0 / 5.0 + q2 * (-4.0 / 7.0 + q2 / 9.0))));
        (0.5 - 315.0 / 256.0 * f).max(0.0)
    }

    /// `Ψ(d) = ∫_{plane at d} W_poly6 dA = −dΦ/dd = 315/(256 h) (1 − q²)⁴`, in 1/m.
    #[inline]
    pub fn poly6_plane(&self, d: f32) -> f32 {
        if d >= self.h {
            return 0.0;
        }
        let q = d.max(0.0) / self.h;
        let a = 1.0 - q * q;
        315.0 / (256.0 * self.h) * (a * a) * (a * a)
    }

    /// `d²Φ/dd² = 315/(32 h²) q (1 − q²)³`: the Laplacian of `Φ` along the wall normal, in 1/m².
    #[inline]
    pub fn poly6_half_space_laplacian(&self, d: f32) -> f32 {
        if d >= self.h {
            return 0.0;
        }
        let q = d.max(0.0) / self.h;
        let a = 1.0 - q * q;
        315.0 / (32.0 * self.h * self.h) * q * a * a * a
    }
}

#[cfg(test)]
mod tests {
    //! Kernel properties, all three kernels in one place.
    use super::*;

    /// ∫ f(|r|) dV over the ball of radius h by the midpoint rule in r (4π r² dr).
    fn radial_integral(h: f32, f: impl Fn(f32) -> f32) -> f64 {
        let n = 200_000;
        let dr = h as f64 / n as f64;
        (0..n)
            .map(|i| {
                let r = (i as f64 + 0.5) * dr;
                4.0 * std::f64::consts::PI * r * r * f(r as f32) as f64 * dr
            })
            .sum()
    }

    #[test]
    fn kernels_integrate_to_one() {
        for h in [0.01_f32, 0.0457, 0.1, 1.0] {
            let k = Kernels::new(h);
            let poly6 = radial_integral(h, |r| k.poly6(r * r));
            let spiky = radial_integral(h, |r| k.spiky(r));
            let visc = radial_integral(h, |r| k.viscosity(r));
            for (name, v) in [("poly6", poly6), ("spiky", spiky), ("viscosity", visc)] {
                assert!(
                    (v - 1.0).abs() < 0.005,
                    "∫{name} dV = {v} for h = {h}, expected 1 within 0.5 %"
                );
            }
        }
    }

    #[test]
    fn kernels_integrate_to_one_on_a_cartesian_grid() {
        // An independent quadrature (not using the radial symmetry) for poly6 and spiky.
        let h = 1.0_f32;
        let k = Kernels::new(h);
        let n = 120;
        let d = 2.0 * h / n as f32;
        let (mut p, mut s) = (0.0_f64, 0.0_f64);
        for i in 0..n {
            for j in 0..n {
                for l in 0..n {
                    let r = Vec3::new(
                        -h + (i as f32 + 0.5) * d,
                        -h + (j as f32 + 0.5) * d,
                        -h + (l as f32 + 0.5) * d,
                    );
                    p += k.poly6(r.length_squared()) as f64;
                    s += k.spiky(r.length()) as f64;
                }
            }
        }
        let dv = (d as f64).powi(3);
        assert!((p * dv - 1.0).abs() < 0.005, "grid ∫poly6 = {}", p * dv);
        assert!((s * dv - 1.0).abs() < 0.005, "grid ∫spiky = {}", s * dv);
    }

    #[test]
    fn kernels_vanish_outside_support() {
        let h = 0.04;
        let k = Kernels::new(h);
        for r in [h, h * 1.0001, 2.0 * h, 1e3] {
            let v = Vec3::new(r, 0.0, 0.0);
            assert_eq!(k.poly6(r * r), 0.0, "poly6 at r = {r}");
            assert_eq!(k.poly6_grad(v), Vec3::ZERO, "∇poly6 at r = {r}");
            assert_eq!(k.poly6_laplacian(r * r), 0.0, "∇²poly6 at r = {r}");
            assert_eq!(k.spiky(r), 0.0, "spiky at r = {r}");
            assert_eq!(k.spiky_grad(v), Vec3::ZERO, "∇spiky at r = {r}");
            assert_eq!(k.viscosity(r), 0.0, "visc at r = {r}");
            assert_eq!(k.viscosity_laplacian(r), 0.0, "∇²visc at r = {r}");
        }
        // ... and approach zero continuously at the border.
        let r = h * 0.999;
        assert!(k.poly6(r * r) < 1e-6 * k.poly6(0.0));
        assert!(k.spiky(r) < 1e-6 * k.spiky(0.0));
        assert!(k.viscosity_laplacian(r) < 2e-3 * k.viscosity_laplacian(0.0));
    }

    #[test]
    fn gradients_are_odd_and_point_inwards() {
        let k = Kernels::new(0.05);
        let mut seed = 12345_u32;
        let mut rnd = || {
            seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
            (seed >> 8) as f32 / (1 << 24) as f32 * 0.1 - 0.05
        };
        for _ in 0..1000 {
            let r = Vec3::new(rnd(), rnd(), rnd());
            assert_eq!(k.poly6_grad(-r), -k.poly6_grad(r), "∇poly6 not odd at {r}");
            assert_eq!(k.spiky_grad(-r), -k.spiky_grad(r), "∇spiky not odd at {r}");
            if r.length() < 0.05 {
                // Both gradients point towards the centre (W decreases outwards).
                assert!(k.poly6_grad(r).dot(r) <= 0.0);
                assert!(k.spiky_grad(r).dot(r) < 0.0);
            }
        }
    }

    #[test]
    fn gradients_match_finite_differences() {
        let k = Kernels::new(0.05);
        let r = Vec3::new(0.011, -0.017, 0.02);
        let e = 1e-5_f32;
        for axis in 0..3 {
            let mut d = Vec3::ZERO;
            d[axis] = e;
            let fd_poly =
                (k.poly6((r + d).length_squared()) - k.poly6((r - d).length_squared())) / (2.0 * e);
            let fd_spiky = (k.spiky((r + d).length()) - k.spiky((r - d).length())) / (2.0 * e);
            let g_poly = k.poly6_grad(r)[axis];
            let g_spiky = k.spiky_grad(r)[axis];
            assert!(
                (fd_poly - g_poly).abs() < 1e-2 * g_poly.abs().max(1.0),
                "∇poly6[{axis}]: {g_poly} vs finite difference {fd_poly}"
            );
            assert!(
                (fd_spiky - g_spiky).abs() < 1e-2 * g_spiky.abs().max(1.0),
                "∇spiky[{axis}]: {g_spiky} vs finite difference {fd_spiky}"
            );
        }
    }

    #[test]
    fn laplacians_match_radial_formula() {
        // ∇²f = f'' + 2 f'/r for a radial function, by central differences.
        let h = 1.0_f32;
        let k = Kernels::new(h);
        for r in [0.2_f32, 0.5, 0.8] {
            // Step large enough for f32 round-off (eps·f/e²) to stay below 0.1 %.
            let e = 4e-3_f32;
            let f = |x: f32| k.poly6(x * x);
            let lap =
                (f(r + e) - 2.0 * f(r) + f(r - e)) / (e * e) + (f(r + e) - f(r - e)) / (e * r);
            let exact = k.poly6_laplacian(r * r);
            assert!(
                (lap - exact).abs() < 1e-2 * exact.abs(),
                "∇²poly6({r}) = {exact}, fd {lap}"
            );
            let g = |x: f32| k.viscosity(x);
            let lap =
                (g(r + e) - 2.0 * g(r) + g(r - e)) / (e * e) + (g(r + e) - g(r - e)) / (e * r);
            let exact = k.viscosity_laplacian(r);
            assert!(
                (lap - exact).abs() < 2e-2 * exact.abs(),
                "∇²visc({r}) = {exact}, fd {lap}"
            );
        }
    }

    #[test]
    fn coincident_particles_give_finite_values() {
        let k = Kernels::new(0.04);
        assert_eq!(k.spiky_grad(Vec3::ZERO), Vec3::ZERO);
        assert_eq!(k.poly6_grad(Vec3::ZERO), Vec3::ZERO);
        let tiny = Vec3::splat(1e-30);
        assert!(k.spiky_grad(tiny).is_finite());
        assert!(k.spiky_grad_magnitude(0.0).is_finite());
        assert!(k.poly6(0.0).is_finite() && k.poly6(0.0) > 0.0);
        assert!(k.poly6_laplacian(0.0).is_finite());
        assert!(k.viscosity_laplacian(0.0).is_finite());
    }

    #[test]
    fn viscosity_laplacian_is_nonnegative_inside() {
        let h = 0.04;
        let k = Kernels::new(h);
        for i in 0..=1000 {
            let r = h * i as f32 / 1000.0;
            assert!(k.viscosity_laplacian(r) >= 0.0, "∇²W_visc({r}) < 0");
        }
        assert!(k.viscosity_laplacian(0.5 * h) > 0.0);
    }

    #[test]
    fn wall_integrals_match_quadrature() {
        let h = 1.0_f32;
        let k = Kernels::new(h);
        let n = 160;
        let c = 2.0 * h / n as f32;
        for d in [0.0_f32, 0.1, 0.35, 0.7, 0.95] {
            // Brute-force sums over a Cartesian grid of the region z > d / the plane z = d.
            let (mut vol, mut plane_p) = (0.0_f64, 0.0_f64);
            for i in 0..n {
                for j in 0..n {
                    let x = -h + (i as f32 + 0.5) * c;
                    let y = -h + (j as f32 + 0.5) * c;
                    plane_p += k.poly6(x * x + y * y + d * d) as f64;
                    for l in 0..n {
                        let z = d + (l as f32 + 0.5) * c * 0.5;
                        vol += k.poly6(x * x + y * y + z * z) as f64;
                    }
                }
            }
            let da = (c as f64).powi(2);
            let checks = [
                (
                    "Φ_poly6",
                    vol * da * c as f64 * 0.5,
                    k.poly6_half_space(d) as f64,
                ),
                ("Ψ_poly6", plane_p * da, k.poly6_plane(d) as f64),
            ];
            for (name, num, exact) in checks {
                assert!(
                    (num - exact).abs() < 0.01 * exact.max(1e-3) + 1e-4,
                    "{name}({d}) = {exact}, quadrature {num}"
                );
            }
            // The Laplacian is the derivative of the plane integral: −dΨ/dd.
            let e = 1e-3;
            let fd = -(k.poly6_plane(d + e) - k.poly6_plane((d - e).max(0.0)))
                / (d + e - (d - e).max(0.0));
            let exact = k.poly6_half_space_laplacian(d);
            assert!(
                (fd - exact).abs() < 0.02 * exact.abs().max(1.0),
                "Φ''({d}) = {exact}, fd {fd}"
            );
        }
        assert!((k.poly6_half_space(0.0) - 0.5).abs() < 1e-6);
        assert_eq!(k.poly6_half_space(h), 0.0);
    }
}
