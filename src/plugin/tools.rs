//! The player's hand in the water (issue 11): push, pull and stir as a force field that
//! follows the cursor while the tool is held — the paper's mouse interaction (Müller et al.
//! 2003, section 3.3 and figure 4: "the user can interact with the fluid ... by applying
//! forces") and its stirred glass (figure 3).
//!
//! The app (or a test, or a script) sets [`FluidTool`]: what the tool does, where the cursor
//! ray meets the water, its radius and strength. [`sync_tool`] keeps one [`ToolField`] entity
//! with the matching [`FluidForceField`] while the tool is held and removes it on release, so
//! the tool costs nothing when unused (no field, no pass). [`water_hit`] finds where a ray
//! meets the water.

use super::{FluidForceField, FluidState};
use crate::scene::TimedField;
use crate::sph::{FieldKind, ForceField};
use bevy::prelude::*;

/// What the tool does while held.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ToolAction {
    /// Pushes the water radially away from the point (the paper's figure 4).
    #[default]
    Push,
    /// Pulls it towards the point.
    Pull,
    /// Swirls it about a vertical axis through the point, counter-clockwise seen from above
    /// (right-handed about +y; the paper's figure 3).
    Stir,
}

impl ToolAction {
    /// A short name for the panel.
    pub fn name(&self) -> &'static str {
        match self {
            ToolAction::Push => "push",
            ToolAction::Pull => "pull",
            ToolAction::Stir => "stir",
        }
    }
}

/// The tool's state. `held: false` (the default) means no field.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct FluidTool {
    /// What the tool does.
    pub action: ToolAction,
    /// Whether it acts now (the mouse button is down).
    pub held: bool,
    /// Where it acts, m (the cursor ray's hit on the water, [`water_hit`]).
    pub point: Vec3,
    /// Radius of action, m (> 0). Default 0.1.
    pub radius: f32,
    /// Acceleration at the centre, m/s² (> 0; falls off linearly to the radius). Default 40.
    pub strength: f32,
}

impl Default for FluidTool {
    fn default() -> Self {
        Self {
            action: ToolAction::Push,
            held: false,
            point: Vec3::ZERO,
            radius: 0.1,
            strength: 40.0,
        }
    }
}

impl FluidTool {
    /// The force field the tool applies now, if held.
    pub fn field(&self) -> Option<ForceField> {
        if !self.held {
            return None;
        }
        let (kind, strength) = match self.action {
            ToolAction::Push => (FieldKind::Radial, self.strength),
            ToolAction::Pull => (FieldKind::Radial, -self.strength),
            ToolAction::Stir => (FieldKind::Swirl { axis: Vec3::Y }, self.strength),
        };
        ForceField::new(kind, self.point, self.radius, strength).ok()
    }
}

/// Marks the force-field entity of [`FluidTool`].
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct ToolField;

/// [`super::FluidSystems::Settings`], with [`FluidTool`]: one [`ToolField`] entity carries the
/// tool's field while it is held (moved with the cursor), none otherwise.
pub(crate) fn sync_tool(
    mut commands: Commands,
    tool: Res<FluidTool>,
    mut fields: Query<(Entity, &mut FluidForceField), With<ToolField>>,
) {
    let want = tool.field();
    let mut existing = fields.iter_mut();
    match (want, existing.next()) {
        (Some(field), Some((_, mut f))) => {
            if f.0.field != field {
                f.0.field = field;
            }
        }
        (Some(field), None) => {
            commands.spawn((
                Name::new("tool"),
                ToolField,
                FluidForceField(TimedField {
                    field,
                    start: 0.0,
                    stop: None,
                }),
            ));
        }
        (None, Some((e, _))) => commands.entity(e).despawn(),
        (None, None) => {}
    }
    for (e, _) in existing {
        commands.entity(e).despawn();
    }
}

/// Where the ray from `origin` along `direction` first passes within `reach` of a particle
/// of `fluids` (the water's surface as the cursor sees it), or `None` if it misses all water.
/// Brute force over the particles (a few thousand in play), once per frame while a tool is
/// held.
pub fn water_hit<'a>(
    fluids: impl IntoIterator<Item = &'a FluidState>,
    origin: Vec3,
    direction: Vec3,
    reach: f32,
) -> Option<Vec3> {
    let d = direction.try_normalize()?;
    let mut best = f32::INFINITY;
    for f in fluids {
        for &x in &f.0.particles.position {
            let along = (x - origin).dot(d);
            // Its entry point is at least `along − reach` down the ray.
            if along <= 0.0 || along - reach >= best {
                continue;
            }
            let off2 = (x - origin).length_squared() - along * along;
            if off2 < reach * reach {
                // The entry point of the ray into this particle's ball.
                let t = along - (reach * reach - off2).max(0.0).sqrt();
                best = best.min(t.max(0.0));
            }
        }
    }
    best.is_finite().then(|| origin + d * best)
}
