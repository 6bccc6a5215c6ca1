//! Instanced point splats: one instance per particle in one vertex buffer, drawn with one
//! instanced draw call per fluid (a unit quad, instanced), no entity per particle. Works on
//! WebGL2: the per-particle data is a vertex buffer with instance step, no storage buffer.
//!
//! Main world: [`SplatInstances`] on a fluid's splat entity holds the instances, refilled in
//! place each frame. Render world: the instances are copied into a reused staging vector
//! (extract), then into a GPU buffer that only grows (prepare), and drawn in the transparent
//! 3D phase by a pipeline specialised from Bevy's mesh pipeline with our vertex and fragment
//! shader (`splat.wesl`).

use bevy::camera::visibility::NoFrustumCulling;
use bevy::core_pipeline::core_3d::{Transparent3d, TransparentSortingInfo3d};
use bevy::ecs::system::{SystemParamItem, lifetimeless::SRes};
use bevy::mesh::{MeshVertexBufferLayoutRef, VertexBufferLayout};
use bevy::pbr::{
    MeshPipeline, MeshPipelineKey, MeshPipelineSystems, RenderMeshInstances, SetMeshBindGroup,
    SetMeshViewBindGroup, SetMeshViewBindingArrayBindGroup, ViewKeyCache,
};
use bevy::platform::collections::HashMap;
use bevy::prelude::*;
use bevy::render::extract_component::{ExtractComponent, ExtractComponentPlugin};
use bevy::render::mesh::{RenderMesh, RenderMeshBufferInfo, allocator::MeshAllocator};
use bevy::render::render_asset::RenderAssets;
use bevy::render::render_phase::{
    AddRenderCommand, DrawFunctions, PhaseItem, PhaseItemExtraIndex, RenderCommand,
    RenderCommandResult, SetItemPipeline, TrackedRenderPass, ViewSortedRenderPhases,
};
use bevy::render::render_resource::*;
use bevy::render::renderer::{RenderDevice, RenderQueue};
use bevy::render::sync_component::SyncComponent;
use bevy::render::sync_world::MainEntity;
use bevy::render::view::ExtractedView;
use bevy::render::{Extract, ExtractSchedule, Render, RenderApp, RenderStartup, RenderSystems};
use bytemuck::{Pod, Zeroable};

/// One splat: what the vertex shader reads per instance (36 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct SplatInstance {
    /// Centre in world space (metres).
    pub centre: [f32; 3],
    /// Radius in metres.
    pub radius: f32,
    /// Unit normal the disc faces (oriented splats).
    pub normal: [f32; 3],
    /// 1: a disc facing `normal`; 0: a camera-facing sphere impostor.
    pub oriented: f32,
    /// sRGB colour and alpha, one byte each.
    pub colour: [u8; 4],
}

/// The splats of one fluid, refilled in place each frame (the vector keeps its memory).
#[derive(Component, Clone, Debug, Default)]
#[require(NoFrustumCulling)]
pub struct SplatInstances(pub Vec<SplatInstance>);

/// Marks an entity whose [`SplatInstances`] are drawn (in the render world too).
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct SplatDraw;

impl SyncComponent<RenderApp> for SplatDraw {
    type Target = Self;
}

impl ExtractComponent<RenderApp> for SplatDraw {
    type QueryData = ();
    type QueryFilter = With<SplatInstances>;
    type Out = Self;

    fn extract_component(_: ()) -> Option<Self> {
        Some(SplatDraw)
    }
}

/// The unit quad every splat instances (corners at ±1 in x and y).
pub fn quad_mesh() -> Mesh {
    use bevy::asset::RenderAssetUsages;
    use bevy::mesh::{Indices, PrimitiveTopology};
    Mesh::new(
        PrimitiveTopology::TriangleList,
        RenderAssetUsages::RENDER_WORLD,
    )
    .with_inserted_attribute(
        Mesh::ATTRIBUTE_POSITION,
        vec![
            [-1.0, -1.0, 0.0],
            [1.0, -1.0, 0.0],
            [1.0, 1.0, 0.0],
            [-1.0, 1.0, 0.0],
        ],
    )
    .with_inserted_indices(Indices::U16(vec![0, 1, 2, 0, 2, 3]))
}

/// Registers the splat pipeline in the render app.
pub struct SplatPlugin;

impl Plugin for SplatPlugin {
    fn build(&self, app: &mut App) {
        app.add_plugins(ExtractComponentPlugin::<SplatDraw>::default());
        let Some(render_app) = app.get_sub_app_mut(RenderApp) else {
            return;
        };
        render_app
            .init_resource::<SplatBuffers>()
            .add_render_command::<Transparent3d, DrawSplats>()
            .init_resource::<SpecializedMeshPipelines<SplatPipeline>>()
            .add_systems(ExtractSchedule, extract_splats)
            .add_systems(RenderStartup, init_pipeline.after(MeshPipelineSystems))
            .add_systems(
                Render,
                (
                    queue_splats.in_set(RenderSystems::QueueMeshes),
                    prepare_splat_buffers.in_set(RenderSystems::PrepareResources),
                ),
            );
    }

    fn finish(&self, app: &mut App) {
        // The shader goes into the main world's assets (the render world gets it from there).
        let Some(mut shaders) = app.world_mut().get_resource_mut::<Assets<Shader>>() else {
            return;
        };
        let shader = shaders.add(Shader::from_wesl(
            include_str!("splat.wesl"),
            "tidepool/splat.wesl",
        ));
        if let Some(render_app) = app.get_sub_app_mut(RenderApp) {
            render_app.insert_resource(SplatShader(shader));
        }
    }
}

#[derive(Resource)]
struct SplatShader(Handle<Shader>);

/// Per splat entity in the render world: the staged instances and their GPU buffer.
#[derive(Default)]
struct GpuSplats {
    staging: Vec<SplatInstance>,
    buffer: Option<Buffer>,
    capacity: usize,
    len: usize,
    seen: bool,
}

#[derive(Resource, Default)]
struct SplatBuffers(HashMap<MainEntity, GpuSplats>);

fn extract_splats(
    mut buffers: ResMut<SplatBuffers>,
    splats: Extract<Query<(Entity, &SplatInstances)>>,
) {
    for g in buffers.0.values_mut() {
        g.seen = false;
    }
    for (entity, s) in &splats {
        let g = buffers.0.entry(MainEntity::from(entity)).or_default();
        g.staging.clear();
        g.staging.extend_from_slice(&s.0);
        g.seen = true;
    }
    buffers.0.retain(|_, g| g.seen);
}

fn prepare_splat_buffers(
    mut buffers: ResMut<SplatBuffers>,
    device: Res<RenderDevice>,
    queue: Res<RenderQueue>,
) {
    for g in buffers.0.values_mut() {
        g.len = g.staging.len();
        if g.len == 0 {
            continue;
        }
        if g.buffer.is_none() || g.capacity < g.len {
            // Grow by half again, so a pouring tap does not reallocate every frame.
            g.capacity = (g.len * 3 / 2).max(1024);
            g.buffer = Some(device.create_buffer(&BufferDescriptor {
                label: Some("tidepool splat instances"),
                size: (g.capacity * size_of::<SplatInstance>()) as u64,
                usage: BufferUsages::VERTEX | BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }));
        }
        if let Some(buffer) = &g.buffer {
            queue.write_buffer(buffer, 0, bytemuck::cast_slice(&g.staging));
        }
    }
}

#[derive(Resource)]
struct SplatPipeline {
    shader: Handle<Shader>,
    mesh_pipeline: MeshPipeline,
}

fn init_pipeline(
    mut commands: Commands,
    shader: Res<SplatShader>,
    mesh_pipeline: Res<MeshPipeline>,
) {
    commands.insert_resource(SplatPipeline {
        shader: shader.0.clone(),
        mesh_pipeline: mesh_pipeline.clone(),
    });
}

impl SpecializedMeshPipeline for SplatPipeline {
    type Key = MeshPipelineKey;

    fn specialize(
        &self,
        key: Self::Key,
        layout: &MeshVertexBufferLayoutRef,
    ) -> Result<RenderPipelineDescriptor, SpecializedMeshPipelineError> {
        let mut descriptor = self.mesh_pipeline.specialize(key, layout)?;
        descriptor.label = Some("tidepool splat pipeline".into());
        descriptor.vertex.shader = self.shader.clone();
        let f4 = VertexFormat::Float32x4.size();
        descriptor.vertex.buffers.push(VertexBufferLayout {
            array_stride: size_of::<SplatInstance>() as u64,
            step_mode: VertexStepMode::Instance,
            attributes: vec![
                // Locations 0-2 are the mesh's position, normal and uv.
                VertexAttribute {
                    format: VertexFormat::Float32x4,
                    offset: 0,
                    shader_location: 3,
                },
                VertexAttribute {
                    format: VertexFormat::Float32x4,
                    offset: f4,
                    shader_location: 4,
                },
                VertexAttribute {
                    format: VertexFormat::Unorm8x4,
                    offset: 2 * f4,
                    shader_location: 5,
                },
            ],
        });
        // Both sides of a disc are drawn (a splat seen from behind is still water).
        descriptor.primitive.cull_mode = None;
        if let Some(fragment) = descriptor.fragment.as_mut() {
            fragment.shader = self.shader.clone();
        }
        Ok(descriptor)
    }
}

#[allow(clippy::too_many_arguments)]
fn queue_splats(
    draw_functions: Res<DrawFunctions<Transparent3d>>,
    pipeline: Res<SplatPipeline>,
    mut pipelines: ResMut<SpecializedMeshPipelines<SplatPipeline>>,
    pipeline_cache: Res<PipelineCache>,
    meshes: Res<RenderAssets<RenderMesh>>,
    render_mesh_instances: Res<RenderMeshInstances>,
    splats: Query<(Entity, &MainEntity), With<SplatDraw>>,
    mut phases: ResMut<ViewSortedRenderPhases<Transparent3d>>,
    views: Query<&ExtractedView>,
    view_key_cache: Res<ViewKeyCache>,
) {
    let draw = draw_functions.read().id::<DrawSplats>();
    for view in &views {
        let Some(phase) = phases.get_mut(&view.retained_view_entity) else {
            continue;
        };
        let Some(&view_key) = view_key_cache.get(&view.retained_view_entity) else {
            continue;
        };
        for (entity, main_entity) in &splats {
            let Some(instance) = render_mesh_instances.render_mesh_queue_data(*main_entity) else {
                continue;
            };
            let Some(mesh) = meshes.get(instance.mesh_asset_id()) else {
                continue;
            };
            let key = view_key
                | MeshPipelineKey::from_primitive_topology_and_strip_index(
                    mesh.primitive_topology(),
                    mesh.index_format(),
                );
            let Ok(id) = pipelines.specialize(&pipeline_cache, &pipeline, key, &mesh.layout) else {
                continue;
            };
            phase.add_retained(Transparent3d {
                // Opaque discs with depth writes: their order among the transparent items
                // only matters for the surface mesh, which is not drawn with them.
                sorting_info: TransparentSortingInfo3d::Sorted {
                    mesh_center: Vec3::ZERO,
                    depth_bias: 0.0,
                },
                entity: (entity, *main_entity),
                pipeline: id,
                draw_function: draw,
                distance: 0.0,
                batch_range: 0..1,
                extra_index: PhaseItemExtraIndex::None,
                indexed: true,
            });
        }
    }
}

type DrawSplats = (
    SetItemPipeline,
    SetMeshViewBindGroup<0>,
    SetMeshViewBindingArrayBindGroup<1>,
    SetMeshBindGroup<2>,
    DrawSplatInstances,
);

struct DrawSplatInstances;

impl<P: PhaseItem> RenderCommand<P> for DrawSplatInstances {
    type Param = (
        SRes<RenderAssets<RenderMesh>>,
        SRes<RenderMeshInstances>,
        SRes<MeshAllocator>,
        SRes<SplatBuffers>,
    );
    type ViewQuery = ();
    type ItemQuery = ();

    fn render<'w>(
        item: &P,
        _view: (),
        _entity: Option<()>,
        (meshes, render_mesh_instances, mesh_allocator, buffers): SystemParamItem<
            'w,
            '_,
            Self::Param,
        >,
        pass: &mut TrackedRenderPass<'w>,
    ) -> RenderCommandResult {
        let mesh_allocator = mesh_allocator.into_inner();
        let Some(splats) = buffers.into_inner().0.get(&item.main_entity()) else {
            return RenderCommandResult::Skip;
        };
        let (Some(buffer), n) = (&splats.buffer, splats.len) else {
            return RenderCommandResult::Skip;
        };
        if n == 0 {
            return RenderCommandResult::Skip;
        }
        let Some(instance) = render_mesh_instances.render_mesh_queue_data(item.main_entity())
        else {
            return RenderCommandResult::Skip;
        };
        let id = instance.mesh_asset_id();
        let Some(gpu_mesh) = meshes.into_inner().get(id) else {
            return RenderCommandResult::Skip;
        };
        let Some(vertices) = mesh_allocator.mesh_vertex_slice(&id) else {
            return RenderCommandResult::Skip;
        };
        pass.set_vertex_buffer(0, vertices.buffer.slice(..));
        pass.set_vertex_buffer(1, buffer.slice(..));
        match &gpu_mesh.buffer_info {
            RenderMeshBufferInfo::Indexed {
                index_format,
                count,
            } => {
                let Some(indices) = mesh_allocator.mesh_index_slice(&id) else {
                    return RenderCommandResult::Skip;
                };
                pass.set_index_buffer(indices.buffer.slice(..), *index_format);
                pass.draw_indexed(
                    indices.range.start..(indices.range.start + count),
                    vertices.range.start as i32,
                    0..n as u32,
                );
            }
            RenderMeshBufferInfo::NonIndexed => {
                pass.draw(vertices.range, 0..n as u32);
            }
        }
        RenderCommandResult::Success
    }
}
