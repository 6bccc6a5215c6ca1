//! Contact clamps of a body's predicted motion. Within one tick of a game engine the fluid
//! moves a dynamic body by its own substeps, a prediction that knows no contacts; the engine
//! will stop the body at the container's walls and at fixed colliders, so the prediction does
//! too (else the fluid would see the body inside a wall, and particles would be caught between
//! the two). Each clamp moves the body back by the deepest overshoot and removes the velocity
//! into the obstacle (an inelastic contact, as the engine's at rest), nothing else.

use super::body::BodyMotion;
use super::collider::RigidBoundary;
use glam::Vec3;

/// Keeps a body inside the box `[lo, hi]`: if any of its `points` (local frame, e.g. its
/// boundary samples) posed by `motion` sticks out, the body moves back by the deepest
/// overshoot along each axis, and its velocity into that wall is removed. Returns the shift.
pub fn clamp_to_box(motion: &mut BodyMotion, points: &[Vec3], lo: Vec3, hi: Vec3) -> Vec3 {
    let (mut below, mut above) = (Vec3::ZERO, Vec3::ZERO);
    for p in points {
        let x = motion.translation + motion.rotation * *p;
        below = below.max(lo - x);
        above = above.max(x - hi);
    }
    let shift = below.max(Vec3::ZERO) - above.max(Vec3::ZERO);
    if shift != Vec3::ZERO {
        motion.translation += shift;
        motion.center_of_mass += shift;
        for a in 0..3 {
            if shift[a] * motion.linear_velocity[a] < 0.0 {
                motion.linear_velocity[a] = 0.0;
            }
        }
    }
    shift
}

/// Moves a body out of a fixed or kinematic collider `other` posed by `pose`: the deepest of
/// the body's `points` (local frame) inside it, judged from where it was before the body moved
/// by `step` in this substep, sets the push along that surface's normal; the body's velocity
/// into the surface is removed. Returns the depth it was moved by, if it was inside.
pub fn clamp_out_of(
    motion: &mut BodyMotion,
    points: &[Vec3],
    step: Vec3,
    other: &RigidBoundary,
    pose: &BodyMotion,
) -> Option<f32> {
    let mut deepest: Option<(f32, Vec3)> = None;
    for p in points {
        let x = motion.translation + motion.rotation * *p;
        if let Some((q, n)) = other.penetration(pose, x, x - step) {
            let depth = (q - x).dot(n);
            if deepest.is_none_or(|(d, _)| depth > d) {
                deepest = Some((depth, n));
            }
        }
    }
    let (depth, n) = deepest?;
    motion.translation += n * depth;
    motion.center_of_mass += n * depth;
    let vn = motion.linear_velocity.dot(n);
    if vn < 0.0 {
        motion.linear_velocity -= n * vn;
    }
    Some(depth)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::FluidParams;
    use crate::sph::rigid::Shape;
    use glam::Quat;

    fn cube_corners(half: f32) -> Vec<Vec3> {
        (0..8)
            .map(|k| {
                let s = |b: i32| if k & b != 0 { half } else { -half };
                Vec3::new(s(1), s(2), s(4))
            })
            .collect()
    }

    #[test]
    fn a_body_through_the_floor_and_a_side_wall_is_put_back_and_stopped() {
        let corners = cube_corners(0.1);
        let mut m = BodyMotion::at_rest(Vec3::new(0.95, 0.05, 0.5), Quat::IDENTITY);
        m.linear_velocity = Vec3::new(1.0, -2.0, 0.5);
        let shift = clamp_to_box(&mut m, &corners, Vec3::ZERO, Vec3::ONE);
        assert!(
            (shift - Vec3::new(-0.05, 0.05, 0.0)).length() < 1e-6,
            "shift {shift}"
        );
        assert!(
            (m.translation - Vec3::new(0.9, 0.1, 0.5)).length() < 1e-6,
            "at {}",
            m.translation
        );
        assert_eq!(
            m.center_of_mass, m.translation,
            "the centre of mass moves along"
        );
        assert_eq!(
            m.linear_velocity,
            Vec3::new(0.0, 0.0, 0.5),
            "velocity into the walls removed, along them kept"
        );
        // Inside, nothing changes.
        let before = m;
        assert_eq!(
            clamp_to_box(&mut m, &corners, Vec3::ZERO, Vec3::ONE),
            Vec3::ZERO
        );
        assert_eq!(m, before);
    }

    #[test]
    fn a_rotated_body_is_judged_by_its_posed_points() {
        // A cube turned 45° about z reaches √2 × its half edge down.
        let corners = cube_corners(0.1);
        let mut m = BodyMotion::at_rest(
            Vec3::new(0.5, 0.1, 0.5),
            Quat::from_rotation_z(std::f32::consts::FRAC_PI_4),
        );
        let shift = clamp_to_box(&mut m, &corners, Vec3::ZERO, Vec3::ONE);
        let want = 0.1 * 2f32.sqrt() - 0.1;
        assert!(
            (shift.y - want).abs() < 1e-5,
            "shift {shift} (want y {want})"
        );
    }

    #[test]
    fn a_ball_pressed_into_a_fixed_slab_leaves_it_along_the_slab_normal() {
        let params = FluidParams::water();
        let slab = RigidBoundary::new(
            Shape::Cuboid {
                half_extents: Vec3::new(0.5, 0.05, 0.5),
            },
            &params,
        )
        .expect("slab samples");
        let pose = BodyMotion::at_rest(Vec3::ZERO, Quat::IDENTITY);
        let ball = RigidBoundary::new(Shape::Ball { radius: 0.1 }, &params).expect("ball samples");
        // The ball's lowest point 3 cm into the slab's top face (y = 0.05), moving down.
        let mut m = BodyMotion::at_rest(Vec3::new(0.1, 0.12, -0.2), Quat::IDENTITY);
        m.linear_velocity = Vec3::new(0.3, -1.0, 0.0);
        let step = Vec3::new(0.0, -0.01, 0.0);
        let depth = clamp_out_of(&mut m, ball.points(), step, &slab, &pose).expect("inside");
        let lowest = ball
            .points()
            .iter()
            .map(|p| m.translation.y + p.y)
            .fold(f32::INFINITY, f32::min);
        assert!(
            (lowest - 0.05).abs() < 1e-4,
            "the lowest sample ends on the face: {lowest} (moved {depth})"
        );
        assert!((m.translation.x - 0.1).abs() < 1e-6 && (m.translation.z + 0.2).abs() < 1e-6);
        assert_eq!(
            m.linear_velocity,
            Vec3::new(0.3, 0.0, 0.0),
            "the velocity into the slab is removed"
        );
        // Above the slab: nothing to do.
        m.translation.y += 0.01;
        assert_eq!(
            clamp_out_of(&mut m, ball.points(), step, &slab, &pose),
            None
        );
    }
}
