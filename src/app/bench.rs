//! What drawing a frame costs on the CPU next to stepping it (`tidepool bench --render`): per
//! render mode, filling the splat instances (or extracting the surface and writing it into
//! the Bevy mesh) and copying them as the render world does, against the SPH steps of one
//! 60 Hz frame.

use super::splat::SplatInstance;
use super::{RenderMode, ViewSettings, fill_splats, write_mesh};
use crate::sph::{FluidParams, Solver, scenario};
use crate::surface::{SurfaceMesh, SurfaceMesher};
use bevy::prelude::Mesh;
use std::time::Duration;
use web_time::Instant;

/// One row: a dam break of `particles`, 0.25 s in.
#[derive(Clone, Debug)]
pub struct RenderRow {
    /// Particles.
    pub particles: usize,
    /// One SPH step (median).
    pub step: Duration,
    /// SPH steps per 60 Hz frame at the fluid's dt.
    pub steps_per_frame: u32,
    /// Per render mode: (mode, CPU time per frame (median), bytes handed to the GPU).
    pub modes: Vec<(RenderMode, Duration, usize)>,
}

fn median(mut t: Vec<Duration>) -> Duration {
    t.sort_unstable();
    t[t.len() / 2]
}

/// Times `frames` frames of each mode on a dam break of about `n` particles.
pub fn render(n: usize, frames: usize) -> Result<RenderRow, crate::bench::BenchError> {
    let frames = frames.max(1);
    let mut s = scenario::dam_break(FluidParams::water(), n)?;
    let mut solver = Solver::new();
    for _ in 0..250 {
        solver.step(&mut s.fluid, &s.container, &[])?;
    }
    let step = median(
        (0..frames)
            .map(|_| {
                let t0 = Instant::now();
                solver
                    .step(&mut s.fluid, &s.container, &[])
                    .map(|_| t0.elapsed())
            })
            .collect::<Result<_, _>>()?,
    );
    let steps_per_frame = ((1.0 / 60.0) / s.fluid.params().dt as f64).round() as u32;
    let mut modes = Vec::new();
    let (mut splats, mut staging) = (Vec::<SplatInstance>::new(), Vec::<SplatInstance>::new());
    let mut mesher = SurfaceMesher::for_fluid(&s.fluid);
    let mut surface = SurfaceMesh::default();
    let mut mesh = super::empty_surface_mesh();
    for mode in RenderMode::ALL {
        let settings = ViewSettings {
            mode,
            ..Default::default()
        };
        let mut bytes = 0;
        let mut frame = |mesh: &mut Mesh| {
            let t0 = Instant::now();
            if mode == RenderMode::Surface {
                mesher.mesh(&s.fluid, &mut surface);
                write_mesh(mesh, &surface, &[], &settings);
                bytes = surface.positions.len() * (12 + 12 + 16) + surface.triangles.len() * 12;
            } else {
                fill_splats(&s.fluid, &settings, &mut splats);
                // The render world's copy (extract) of the instances.
                staging.clear();
                staging.extend_from_slice(&splats);
                bytes = staging.len() * size_of::<SplatInstance>();
            }
            t0.elapsed()
        };
        frame(&mut mesh);
        let t = median((0..frames).map(|_| frame(&mut mesh)).collect());
        modes.push((mode, t, bytes));
    }
    Ok(RenderRow {
        particles: s.fluid.len(),
        step,
        steps_per_frame,
        modes,
    })
}

/// The render benchmark as a markdown table.
pub fn render_markdown(rows: &[RenderRow]) -> String {
    let mut s = String::from("| particles | SPH per frame ms |");
    let mut line = String::from("|---:|---:|");
    for m in RenderMode::ALL {
        s += &format!(" {} ms | {} MB |", m.name(), m.name());
        line += "---:|---:|";
    }
    s += "\n";
    s += &line;
    s += "\n";
    for r in rows {
        s += &format!(
            "| {} | {:.1} ({} × {:.2}) |",
            r.particles,
            r.step.as_secs_f64() * 1e3 * r.steps_per_frame as f64,
            r.steps_per_frame,
            r.step.as_secs_f64() * 1e3
        );
        for (_, t, bytes) in &r.modes {
            s += &format!(
                " {:.2} | {:.2} |",
                t.as_secs_f64() * 1e3,
                *bytes as f64 / 1e6
            );
        }
        s += "\n";
    }
    s
}
