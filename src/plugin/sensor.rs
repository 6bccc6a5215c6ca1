//! Particle sensors: a collider with a [`FluidSensor`] (a rapier `Sensor` collider usually)
//! counts the particles of every fluid inside its shape once per tick, after the fluid steps,
//! and with [`FluidSensor::remove`] takes them out: a drain of any collider shape, counted
//! with the drains in [`super::FluidReport::drained`]. A sensor is no boundary of the fluid
//! (nor is any rapier `Sensor` collider): the water flows through it. The shape test is the
//! core's [`Region`].

use super::components::FluidState;
use super::coupling::{FluidShape, shape_of};
use super::systems::FluidReport;
use crate::sph::Region;
use bevy::prelude::*;
use bevy_rapier3d::prelude::Collider;

/// On a collider entity: counts (or removes) the particles inside the collider's shape (or its
/// [`FluidShape`]) each tick. Read `inside` and `counts` after [`super::FluidSystems::Step`].
#[derive(Component, Clone, Debug, Default)]
pub struct FluidSensor {
    /// Remove the particles inside (a drain) instead of only counting them.
    pub remove: bool,
    /// Per fluid entity: the particles inside at the last tick (with `remove`, those removed
    /// then), for every fluid.
    pub counts: Vec<(Entity, usize)>,
    /// The particles inside at the last tick, all fluids (with `remove`, those removed then).
    pub inside: usize,
    /// Particles removed since the sensor was added.
    pub removed: u64,
    /// Why the collider cannot sense (a shape the core has no inside test for), if so.
    pub error: Option<String>,
    region: Option<Region>,
}

impl FluidSensor {
    /// A sensor that counts.
    pub fn counter() -> Self {
        Self::default()
    }

    /// A sensor that removes what enters it (a drain).
    pub fn drain() -> Self {
        Self {
            remove: true,
            ..Self::default()
        }
    }
}

/// A sensor's collider, pose and own fluid shape.
type SensorQuery<'a> = (
    Entity,
    Ref<'a, Collider>,
    &'a GlobalTransform,
    Option<&'a FluidShape>,
    &'a mut FluidSensor,
);

/// [`super::FluidSystems::Apply`]: each sensor counts (or removes) the particles inside it.
pub(crate) fn sense(
    mut sensors: Query<SensorQuery>,
    mut fluids: Query<(Entity, &mut FluidState)>,
    mut report: ResMut<FluidReport>,
) {
    for (entity, collider, global, own, mut sensor) in &mut sensors {
        let (_, rotation, translation) = global.to_scale_rotation_translation();
        let sensor = &mut *sensor;
        if sensor.region.is_none() || collider.is_changed() {
            let shape = own.map_or_else(|| shape_of(&collider), |s| Ok(s.0.clone()));
            match shape
                .and_then(|s| Region::new(s, translation, rotation).map_err(|e| e.to_string()))
            {
                Ok(r) => {
                    sensor.region = Some(r);
                    sensor.error = None;
                }
                Err(e) => {
                    if sensor.error.as_ref() != Some(&e) {
                        warn!("sensor {entity}: {e}; it counts nothing");
                    }
                    sensor.region = None;
                    sensor.error = Some(e);
                }
            }
        }
        sensor.counts.clear();
        sensor.inside = 0;
        let Some(region) = &mut sensor.region else {
            continue;
        };
        region.set_pose(translation, rotation);
        for (fe, mut state) in &mut fluids {
            let n = if sensor.remove {
                let n = region.remove(&mut state.0);
                sensor.removed += n as u64;
                report.drained += n as u64;
                n
            } else {
                region.count(&state.0)
            };
            sensor.counts.push((fe, n));
            sensor.inside += n;
        }
    }
}
