//! Regions: a shape posed in the world that counts, or removes, the particles inside it. The
//! core of the Bevy plugin's `FluidSensor` (a rapier sensor collider that counts the water in
//! a bucket, or drains it); engine-free, so it is tested here alone.

use super::fluid::Fluid;
use super::rigid::{Shape, ShapeError};
use glam::{Mat3, Quat, Vec3};

/// A [`Shape`] at a pose: which particles are inside it.
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    shape: Shape,
    translation: Vec3,
    rotation: Quat,
    /// World bounds of the posed shape (a particle outside them is outside the shape).
    lo: Vec3,
    hi: Vec3,
}

impl Region {
    /// `shape` (checked) with its frame at `translation`, turned by `rotation`.
    pub fn new(shape: Shape, translation: Vec3, rotation: Quat) -> Result<Self, ShapeError> {
        shape.validate()?;
        if !translation.is_finite() || !rotation.is_finite() {
            return Err(ShapeError(format!(
                "a region's pose must be finite, got {translation} and {rotation}"
            )));
        }
        let mut region = Self {
            shape,
            translation,
            rotation: rotation.normalize(),
            lo: Vec3::ZERO,
            hi: Vec3::ZERO,
        };
        region.set_pose(translation, rotation);
        Ok(region)
    }

    /// Moves the region (a sensor on a moving body).
    pub fn set_pose(&mut self, translation: Vec3, rotation: Quat) {
        self.translation = translation;
        self.rotation = rotation.normalize();
        let (lo, hi) = self.shape.local_bounds();
        let (c, e) = (0.5 * (lo + hi), 0.5 * (hi - lo));
        // The rotated box's extent along each world axis: |R| e.
        let m = Mat3::from_quat(self.rotation);
        let extent = Vec3::new(
            m.row(0).abs().dot(e),
            m.row(1).abs().dot(e),
            m.row(2).abs().dot(e),
        );
        let centre = self.translation + self.rotation * c;
        (self.lo, self.hi) = (centre - extent, centre + extent);
    }

    /// The shape.
    pub fn shape(&self) -> &Shape {
        &self.shape
    }

    /// Whether the world point `x` is inside (exact for primitives; for closed meshes by
    /// [`Shape::contains`]'s ray parity, which is slower: fine for a sensor's few particles).
    #[inline]
    pub fn contains(&self, x: Vec3) -> bool {
        x.cmpge(self.lo).all()
            && x.cmple(self.hi).all()
            && self
                .shape
                .contains(self.rotation.inverse() * (x - self.translation))
    }

    /// How many particles of `fluid` are inside.
    pub fn count(&self, fluid: &Fluid) -> usize {
        fluid
            .particles
            .position
            .iter()
            .filter(|x| self.contains(**x))
            .count()
    }

    /// Removes the particles of `fluid` inside (all their arrays alike, see
    /// [`Fluid::remove_particles`]); returns how many.
    pub fn remove(&self, fluid: &mut Fluid) -> usize {
        fluid.remove_particles(|x| !self.contains(x))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::FluidParams;

    /// A 10 × 10 × 10 block of particles at 2 cm spacing, corner at the origin.
    fn block() -> Fluid {
        let s = 0.02;
        let mut points = Vec::new();
        for i in 0..10 {
            for j in 0..10 {
                for k in 0..10 {
                    points.push(Vec3::new(i as f32, j as f32, k as f32) * s + Vec3::splat(0.01));
                }
            }
        }
        Fluid::new(FluidParams::water(), points, Vec3::ZERO).expect("fluid")
    }

    #[test]
    fn a_box_region_counts_the_particles_in_it_and_removes_exactly_those() {
        let mut f = block();
        // Particles sit at odd cm. The slab up to y = 6 cm holds the three layers at 1, 3 and
        // 5 cm; turned about y, it still covers the block's x-z footprint.
        let r = Region::new(
            Shape::Cuboid {
                half_extents: Vec3::new(0.5, 0.06, 0.5),
            },
            Vec3::new(0.1, 0.0, 0.1),
            Quat::from_rotation_y(0.4),
        )
        .expect("region");
        assert_eq!(r.count(&f), 300, "three layers of 100 below 6 cm");
        let ids: Vec<u32> = f.particles.id.clone();
        assert_eq!(r.remove(&mut f), 300);
        assert_eq!(f.len(), 700);
        assert!(
            f.particles.position.iter().all(|x| x.y > 0.06),
            "the layers above stay"
        );
        assert!(
            f.particles.id.iter().all(|i| ids.contains(i)),
            "the others keep their ids"
        );
        assert_eq!(r.count(&f), 0);
    }

    #[test]
    fn a_ball_region_follows_its_pose() {
        let f = block();
        let mut r = Region::new(
            Shape::Ball { radius: 0.031 },
            Vec3::splat(0.08),
            Quat::IDENTITY,
        )
        .expect("region");
        // Particles sit at odd cm: the 8 around (8, 8, 8) cm are √3 cm from it, the next ones
        // √11 cm: 8 inside.
        let brute = |c: Vec3| {
            f.particles
                .position
                .iter()
                .filter(|x| (**x - c).length() < 0.031)
                .count()
        };
        assert_eq!(r.count(&f), brute(Vec3::splat(0.08)));
        assert_eq!(r.count(&f), 8);
        r.set_pose(Vec3::new(0.5, 0.5, 0.5), Quat::IDENTITY);
        assert_eq!(r.count(&f), 0, "moved away from the water");
    }

    #[test]
    fn a_mesh_region_counts_what_its_closed_mesh_holds() {
        let f = block();
        // A closed hollow box's material: its 2 cm walls from 2 to 4 and 16 to 18 cm hold the
        // particles at 3 and 17 cm (surfaces at even cm, particles at odd: none on one).
        let shell = Shape::hollow_box(Vec3::splat(0.06), 0.02).expect("shell");
        let r = Region::new(shell.clone(), Vec3::splat(0.1), Quat::IDENTITY).expect("region");
        let brute = f
            .particles
            .position
            .iter()
            .filter(|x| shell.contains(**x - Vec3::splat(0.1)))
            .count();
        assert_eq!(r.count(&f), brute);
        // The 8³ particles from 3 to 17 cm, less the 6³ of the cavity (5 to 15 cm).
        assert_eq!(brute, 8 * 8 * 8 - 6 * 6 * 6);
    }

    #[test]
    fn a_bad_shape_or_pose_is_refused() {
        assert!(Region::new(Shape::Ball { radius: -1.0 }, Vec3::ZERO, Quat::IDENTITY).is_err());
        assert!(
            Region::new(
                Shape::Ball { radius: 1.0 },
                Vec3::new(f32::NAN, 0.0, 0.0),
                Quat::IDENTITY
            )
            .is_err()
        );
    }
}
