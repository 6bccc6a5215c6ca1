//! Colours of the fluid: the water tint and the ramps for speed, density error and pressure.
//! Plain functions (sRGB bytes), so the colour of a particle is testable without a GPU.

/// The water tint (sRGB): the colour of [`super::ColourMode::Water`].
pub const WATER: [u8; 4] = [38, 112, 204, 255];
/// Surface particles in [`super::RenderMode::SurfaceParticles`] (sRGB).
pub const SURFACE_HIGHLIGHT: [u8; 4] = [250, 196, 40, 255];

/// A sequential ramp for magnitudes (speed, pressure): dark blue → blue → cyan → yellow →
/// white, at `t` in 0..1 (clamped).
pub fn sequential(t: f32) -> [u8; 4] {
    const STOPS: [[f32; 3]; 5] = [
        [20.0, 30.0, 110.0],
        [30.0, 100.0, 210.0],
        [40.0, 200.0, 210.0],
        [240.0, 220.0, 60.0],
        [255.0, 250.0, 235.0],
    ];
    ramp(&STOPS, t)
}

/// A diverging ramp for signed values (density error): blue (−1) → white (0) → red (+1),
/// at `t` in −1..1 (clamped).
pub fn diverging(t: f32) -> [u8; 4] {
    const STOPS: [[f32; 3]; 3] = [
        [40.0, 80.0, 220.0],
        [235.0, 235.0, 235.0],
        [215.0, 40.0, 35.0],
    ];
    ramp(&STOPS, 0.5 * (t + 1.0))
}

fn ramp(stops: &[[f32; 3]], t: f32) -> [u8; 4] {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (stops.len() - 1) as f32;
    let k = (x.floor() as usize).min(stops.len() - 2);
    let f = x - k as f32;
    let (a, b) = (stops[k], stops[k + 1]);
    let c = |i: usize| (a[i] + f * (b[i] - a[i])).round() as u8;
    [c(0), c(1), c(2), 255]
}

/// sRGB bytes as linear floats (for vertex colours of Bevy meshes, which are linear).
pub fn to_linear(c: [u8; 4]) -> [f32; 4] {
    let f = |b: u8| {
        let s = b as f32 / 255.0;
        if s <= 0.04045 {
            s / 12.92
        } else {
            ((s + 0.055) / 1.055).powf(2.4)
        }
    };
    [f(c[0]), f(c[1]), f(c[2]), c[3] as f32 / 255.0]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramps_hit_their_ends_and_clamp() {
        assert_eq!(sequential(0.0), [20, 30, 110, 255]);
        assert_eq!(sequential(1.0), [255, 250, 235, 255]);
        assert_eq!(sequential(7.0), sequential(1.0), "clamped above");
        assert_eq!(sequential(f32::NAN), sequential(0.0), "NaN is the low end");
        assert_eq!(diverging(0.0), [235, 235, 235, 255], "zero is white");
        assert!(diverging(1.0)[0] > 200 && diverging(-1.0)[2] > 200);
        // Monotone brightness along the sequential ramp.
        let lum = |c: [u8; 4]| c[0] as u32 + c[1] as u32 + c[2] as u32;
        for k in 0..20 {
            let (a, b) = (k as f32 / 20.0, (k + 1) as f32 / 20.0);
            assert!(
                lum(sequential(a)) <= lum(sequential(b)),
                "ramp not monotone at {a}"
            );
        }
    }
}
