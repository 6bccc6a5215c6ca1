// Point splats of a fluid, one instance per particle (tidepool::app::splat).
// Instance: centre + radius, normal + oriented flag, colour (sRGB bytes).
// oriented = 1: a disc facing the particle's outward surface normal −n (Müller et al. 2003,
// eq. 24); oriented = 0: a camera-facing disc shaded as a sphere (particles, droplets).
import bevy_pbr::render::mesh_view_bindings::view;
import bevy_pbr::render::view_transformations::position_world_to_clip;

struct Vertex {
    @location(0) position: vec3<f32>,
    @location(3) i_centre_radius: vec4<f32>,
    @location(4) i_normal_oriented: vec4<f32>,
    @location(5) i_colour: vec4<f32>,
};

struct VertexOutput {
    @builtin(position) clip_position: vec4<f32>,
    @location(0) colour: vec4<f32>,
    @location(1) corner: vec2<f32>,
    @location(2) normal: vec3<f32>,
    @location(3) oriented: f32,
};

@vertex
fn vertex(v: Vertex) -> VertexOutput {
    let centre = v.i_centre_radius.xyz;
    let radius = v.i_centre_radius.w;
    let n = v.i_normal_oriented.xyz;
    var right = view.world_from_view[0].xyz;
    var up = view.world_from_view[1].xyz;
    if v.i_normal_oriented.w > 0.5 {
        var a = vec3<f32>(1.0, 0.0, 0.0);
        if abs(n.x) > 0.9 {
            a = vec3<f32>(0.0, 1.0, 0.0);
        }
        right = normalize(cross(n, a));
        up = cross(n, right);
    }
    let world = centre + (v.position.x * right + v.position.y * up) * radius;
    var out: VertexOutput;
    out.clip_position = position_world_to_clip(world);
    // sRGB bytes to linear (the view target is linear).
    out.colour = vec4<f32>(pow(v.i_colour.rgb, vec3<f32>(2.2)), v.i_colour.a);
    out.corner = v.position.xy;
    out.normal = n;
    out.oriented = v.i_normal_oriented.w;
    return out;
}

@fragment
fn fragment(in: VertexOutput) -> @location(0) vec4<f32> {
    let d2 = dot(in.corner, in.corner);
    if d2 > 1.0 {
        discard;
    }
    var n = normalize(in.normal);
    if in.oriented < 0.5 {
        // Sphere impostor: the normal of the ball under this point of the disc.
        let right = view.world_from_view[0].xyz;
        let up = view.world_from_view[1].xyz;
        let back = view.world_from_view[2].xyz;
        n = normalize(in.corner.x * right + in.corner.y * up + sqrt(1.0 - d2) * back);
    }
    // The sandbox's sun (tidepool::app::stage::SUN_DIRECTION, towards the light) and sky.
    let sun = normalize(vec3<f32>(0.35, 1.0, 0.45));
    let diffuse = max(dot(n, sun), 0.0);
    let sky = 0.5 + 0.5 * n.y;
    let c = in.colour.rgb * (0.25 + 0.2 * sky + 0.75 * diffuse);
    return vec4<f32>(c, 1.0);
}
