//! The stage around the fluid: sun with shadows, sky light, a floor under each container, the
//! container's frame, and every rigid body drawn with its collider's shape.

use crate::plugin::{ContainerWall, FluidContainer, FluidShape, shape_of};
use crate::sph::{BoxContainer, Shape};
use bevy::light::GlobalAmbientLight;
use bevy::prelude::*;
use bevy_rapier3d::prelude::{Collider, RigidBody};

/// Towards the sun (the splat shader lights with the same direction).
pub const SUN_DIRECTION: Vec3 = Vec3::new(0.35, 1.0, 0.45);
/// The sky behind the scene (sRGB): a light warm grey, far from the water's blue.
pub const SKY: Color = Color::srgb(0.86, 0.85, 0.82);

/// Light, floor, container frames and body meshes.
pub struct StagePlugin;

impl Plugin for StagePlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(ClearColor(SKY))
            .insert_resource(GlobalAmbientLight {
                color: Color::WHITE,
                brightness: 600.0,
                ..default()
            })
            .add_systems(Startup, spawn_sun)
            // After the fluid views (both add meshes), in a fixed order: no ambiguity.
            .add_systems(
                PostUpdate,
                (stage_containers, attach_body_views)
                    .chain()
                    .after(super::FluidViewSystems::Update),
            );
    }
}

fn spawn_sun(mut commands: Commands) {
    commands.spawn((
        Name::new("sun"),
        DirectionalLight {
            illuminance: 9000.0,
            shadow_maps_enabled: true,
            ..default()
        },
        Transform::from_translation(SUN_DIRECTION.normalize() * 10.0)
            .looking_at(Vec3::ZERO, Vec3::Y),
    ));
}

/// The floor and frame of a fluid's container.
#[derive(Component, Clone, Copy, Debug)]
pub struct StageOf(pub Entity);

fn stage_containers(
    mut commands: Commands,
    containers: Query<(Entity, &FluidContainer), Changed<FluidContainer>>,
    alive: Query<(), With<FluidContainer>>,
    staged: Query<(Entity, &StageOf)>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    for (e, of) in &staged {
        if !alive.contains(of.0) || containers.contains(of.0) {
            commands.entity(e).despawn();
        }
    }
    for (fluid, c) in &containers {
        let c = c.0;
        let size = c.max - c.min;
        let extent = size.max_element();
        let centre = 0.5 * (c.min + c.max);
        let floor = materials.add(StandardMaterial {
            base_color: Color::srgb(0.62, 0.6, 0.56),
            perceptual_roughness: 0.9,
            ..default()
        });
        commands.spawn((
            Name::new("floor"),
            StageOf(fluid),
            Mesh3d(meshes.add(Plane3d::default().mesh().size(8.0 * extent, 8.0 * extent))),
            MeshMaterial3d(floor),
            Transform::from_xyz(centre.x, c.min.y - 0.002 * extent, centre.z),
        ));
        let frame = materials.add(StandardMaterial {
            base_color: Color::srgb(0.25, 0.25, 0.27),
            perceptual_roughness: 0.6,
            ..default()
        });
        let bar = 0.008 * extent;
        for (position, half) in frame_bars(&c, bar) {
            commands.spawn((
                Name::new("container frame"),
                StageOf(fluid),
                Mesh3d(meshes.add(Cuboid::from_size(2.0 * half))),
                MeshMaterial3d(frame.clone()),
                Transform::from_translation(position),
            ));
        }
    }
}

/// The twelve edges of the box as bars of thickness `bar`: (centre, half extents).
fn frame_bars(c: &BoxContainer, bar: f32) -> Vec<(Vec3, Vec3)> {
    let (min, max) = (c.min, c.max);
    let centre = 0.5 * (min + max);
    let half = 0.5 * (max - min);
    let mut bars = Vec::new();
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        for su in [-1.0f32, 1.0] {
            for sv in [-1.0f32, 1.0] {
                let mut p = centre;
                p[u] += su * (half[u] + 0.5 * bar);
                p[v] += sv * (half[v] + 0.5 * bar);
                let mut h = Vec3::splat(0.5 * bar);
                h[axis] = half[axis] + bar;
                bars.push((p, h));
            }
        }
    }
    bars
}

/// Marks a body whose mesh the stage made (or could not make) from its collider.
#[derive(Component, Clone, Copy, Debug)]
pub struct BodyView;

/// The render mesh of a fluid-boundary shape, in the body's frame.
pub fn shape_mesh(shape: &Shape) -> Mesh {
    match shape {
        Shape::Ball { radius } => Sphere::new(*radius).mesh().uv(48, 24),
        Shape::Cuboid { half_extents } => Cuboid::from_size(2.0 * *half_extents).into(),
        Shape::Capsule {
            half_height,
            radius,
        } => Capsule3d::new(*radius, 2.0 * half_height).mesh().into(),
        Shape::Cylinder {
            half_height,
            radius,
        } => Cylinder::new(*radius, 2.0 * half_height)
            .mesh()
            .resolution(48)
            .into(),
        Shape::TriMesh {
            vertices,
            triangles,
        } => {
            // Flat shading: three vertices per triangle with its normal.
            let mut positions = Vec::with_capacity(3 * triangles.len());
            let mut normals = Vec::with_capacity(3 * triangles.len());
            for t in triangles {
                let [a, b, c] = t.map(|i| vertices[i as usize]);
                let n = (b - a).cross(c - a).normalize_or(Vec3::Y);
                for p in [a, b, c] {
                    positions.push(p.to_array());
                    normals.push(n.to_array());
                }
            }
            Mesh::new(
                bevy::mesh::PrimitiveTopology::TriangleList,
                bevy::asset::RenderAssetUsages::RENDER_WORLD,
            )
            .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, positions)
            .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, normals)
        }
    }
}

type NewBodies<'w, 's> = Query<
    'w,
    's,
    (
        Entity,
        &'static Collider,
        Option<&'static RigidBody>,
        Option<&'static FluidShape>,
    ),
    (Without<BodyView>, Without<ContainerWall>, Without<Mesh3d>),
>;

fn attach_body_views(
    mut commands: Commands,
    bodies: NewBodies,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    for (e, collider, body, own) in &bodies {
        let mut entity = commands.entity(e);
        entity.insert(BodyView);
        // The shape the water meets where it is not the collider's own (a hull's mesh).
        let found = own.map_or_else(|| shape_of(collider), |s| Ok(s.0.clone()));
        let shape = match found {
            Ok(s) => s,
            Err(why) => {
                warn!("body {e}: not drawn ({why})");
                continue;
            }
        };
        let fixed = matches!(body, Some(RigidBody::Fixed) | None);
        let material = match (&shape, fixed) {
            // A fixed mesh is a vessel (a glass, a tank): see-through, so the water shows.
            (Shape::TriMesh { .. }, true) => StandardMaterial {
                base_color: Color::srgba(0.92, 0.94, 0.95, 0.22),
                alpha_mode: AlphaMode::Blend,
                perceptual_roughness: 0.05,
                reflectance: 0.6,
                double_sided: true,
                cull_mode: None,
                ..default()
            },
            (_, true) => StandardMaterial {
                base_color: Color::srgb(0.55, 0.55, 0.58),
                perceptual_roughness: 0.7,
                ..default()
            },
            (_, false) => StandardMaterial {
                base_color: Color::srgb(0.85, 0.42, 0.16),
                perceptual_roughness: 0.5,
                ..default()
            },
        };
        entity.insert((
            Mesh3d(meshes.add(shape_mesh(&shape))),
            MeshMaterial3d(materials.add(material)),
        ));
    }
}

/// A camera transform that frames the container: from the front, a little above, the whole
/// box in a vertical field of view of `fov` radians.
pub fn frame_camera(c: &BoxContainer, fov: f32) -> Transform {
    let centre = 0.5 * (c.min + c.max);
    let radius = 0.5 * (c.max - c.min).length();
    let distance = radius / (0.5 * fov).sin();
    let direction = Vec3::new(0.25, 0.55, 1.0).normalize();
    Transform::from_translation(centre + direction * distance).looking_at(centre, Vec3::Y)
}

/// The scene's camera (its `camera` field), or one framing `container` when it has none:
/// the camera's transform and vertical field of view in radians.
pub fn scene_camera(
    scene: Option<&crate::scene::Scene>,
    container: &BoxContainer,
) -> (Transform, f32) {
    match scene.and_then(|s| s.camera.as_ref()) {
        Some(c) => {
            let fov = c.fov_degrees.to_radians();
            let (eye, at) = (Vec3::from_array(c.position), Vec3::from_array(c.look_at));
            (
                Transform::from_translation(eye).looking_at(at, Vec3::Y),
                fov,
            )
        }
        None => {
            let fov = std::f32::consts::FRAC_PI_4;
            (frame_camera(container, fov), fov)
        }
    }
}

/// The cameras' display transform: TonyMcMapface where Bevy's lookup tables are built in
/// (the `tonemapping_luts` feature, native builds), SomewhatBoringDisplayTransform (by the same
/// author, no table) where they are not (the web build).
pub fn tonemapping() -> bevy::render::view::Tonemapping {
    use bevy::render::view::Tonemapping;
    if cfg!(feature = "tonemapping_luts") {
        Tonemapping::TonyMcMapface
    } else {
        Tonemapping::SomewhatBoringDisplayTransform
    }
}
