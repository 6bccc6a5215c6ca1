//! The browser side of the web build (wasm32 only): the page's address, the loading indicator,
//! the figures a test reads off the page, and exports as downloads.

use crate::plugin::{ActiveScene, FluidReport, SlowMotion};
use bevy::prelude::*;
use wasm_bindgen::{JsCast, JsValue};

/// The page's `?…` query (empty when there is none).
pub fn page_search() -> String {
    web_sys::window()
        .and_then(|w| w.location().search().ok())
        .unwrap_or_default()
}

/// Removes the page's `#loading` indicator once frames are drawn, and publishes
/// `window.tidepoolStats` (a JSON string: frames, scene, particles, rigid bodies, simulated
/// time, mean step time, real-time factors, the clock's slow-motion speed, renderer) twice a
/// second for scripts and tests.
#[allow(clippy::too_many_arguments)]
pub fn page_status(
    frames: Res<bevy::diagnostic::FrameCount>,
    report: Res<FluidReport>,
    adapter: Option<Res<bevy::render::renderer::RenderAdapterInfo>>,
    scene: Option<Res<ActiveScene>>,
    slow: Option<Res<SlowMotion>>,
    bodies: Query<(), With<bevy_rapier3d::prelude::RigidBody>>,
    time: Res<Time<Real>>,
    mut last: Local<f32>,
) {
    let Some(window) = web_sys::window() else {
        return;
    };
    // A few frames in, the pipelines have compiled and the picture is there.
    if frames.0 == 3
        && let Some(el) = window
            .document()
            .and_then(|d| d.get_element_by_id("loading"))
    {
        el.remove();
    }
    let now = time.elapsed_secs();
    if now - *last < 0.5 && frames.0 > 3 {
        return;
    }
    *last = now;
    let step_ms = report.total.total() / report.steps.max(1) as f64;
    let stats = serde_json::json!({
        "frames": frames.0,
        "scene": scene.as_deref().map(|s| s.0.name.clone()),
        "particles": report.particles,
        "bodies": bodies.iter().count(),
        "time": report.time,
        "steps": report.steps,
        "step_ms": step_ms,
        "tick_ms": report.last_tick.total(),
        "real_time_factor": report.real_time_factor,
        // Simulated seconds per second of SPH stages since the scene spawned: what the
        // machine can do, whatever the clock runs at.
        "real_time_mean": report.time / (report.total.total() / 1e3).max(1e-9),
        "clock_speed": slow.map_or(1.0, |s| s.speed),
        "density_error_mean_pct": report.density_error_mean_pct,
        "compression_mean_pct": report.compression_mean_pct,
        "solver": report.solver,
        "renderer": adapter.as_deref().map(super::backend_name),
        "warnings": report.warnings,
    });
    let _ = js_sys::Reflect::set(
        &window,
        &JsValue::from_str("tidepoolStats"),
        &JsValue::from_str(&stats.to_string()),
    );
}

thread_local! {
    /// The object URLs of the last downloads, revoked at the next one (revoking one before the
    /// browser has read it would cancel the download).
    static LAST_URLS: std::cell::RefCell<Vec<String>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Offers `bytes` to the browser as a download named `file`.
pub fn download(file: &str, bytes: &[u8], mime: &str) -> Result<(), String> {
    let js = |e: JsValue| format!("{file}: {e:?}");
    let document = web_sys::window()
        .and_then(|w| w.document())
        .ok_or_else(|| format!("{file}: no document"))?;
    let parts = js_sys::Array::of1(&js_sys::Uint8Array::from(bytes));
    let options = web_sys::BlobPropertyBag::new();
    options.set_type(mime);
    let blob =
        web_sys::Blob::new_with_u8_array_sequence_and_options(&parts, &options).map_err(js)?;
    let url = web_sys::Url::create_object_url_with_blob(&blob).map_err(js)?;
    let a: web_sys::HtmlAnchorElement = document
        .create_element("a")
        .map_err(js)?
        .dyn_into()
        .map_err(|_| format!("{file}: no anchor element"))?;
    a.set_href(&url);
    a.set_download(file);
    a.click();
    LAST_URLS.with(|urls| urls.borrow_mut().push(url));
    Ok(())
}

/// Revokes the object URLs of the previous export's downloads.
pub fn forget_downloads() {
    LAST_URLS.with(|urls| {
        for url in urls.borrow_mut().drain(..) {
            let _ = web_sys::Url::revoke_object_url(&url);
        }
    });
}
