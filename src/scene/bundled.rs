//! The play scenes compiled into the binary: what the web build offers (a browser page has no
//! folder to list) and what `?scene=NAME` picks there. A test keeps this list equal to
//! `assets/scenes/`, so a scene added there and not here fails the suite.

/// Every file of `assets/scenes/` as (file name, text), sorted by name.
pub const SCENES: &[(&str, &str)] = &[
    ("boat.ron", include_str!("../../assets/scenes/boat.ron")),
    (
        "dam_break.ron",
        include_str!("../../assets/scenes/dam_break.ron"),
    ),
    (
        "droplet.ron",
        include_str!("../../assets/scenes/droplet.ron"),
    ),
    ("pool.ron", include_str!("../../assets/scenes/pool.ron")),
    ("pour.ron", include_str!("../../assets/scenes/pour.ron")),
    ("splash.ron", include_str!("../../assets/scenes/splash.ron")),
    (
        "stirred_glass.ron",
        include_str!("../../assets/scenes/stirred_glass.ron"),
    ),
    ("tap.ron", include_str!("../../assets/scenes/tap.ron")),
];

/// The scene that opens when none is asked for.
pub const DEFAULT: &str = "pool.ron";

/// The bundled scene `name` as (file name, text): `name` is a file name (`pool.ron`) or its
/// stem (`pool`).
pub fn find(name: &str) -> Option<(&'static str, &'static str)> {
    let name = name.trim();
    SCENES
        .iter()
        .find(|(file, _)| *file == name || file.strip_suffix(".ron") == Some(name))
        .copied()
}

/// The text of the bundled scene `name` (see [`find`]).
pub fn text(name: &str) -> Option<&'static str> {
    find(name).map(|(_, text)| text)
}

/// The bundled scenes' names without `.ron`, for messages.
pub fn names() -> Vec<&'static str> {
    SCENES
        .iter()
        .map(|(file, _)| file.strip_suffix(".ron").unwrap_or(file))
        .collect()
}

/// What a web page's address asks for: `?scene=NAME` (a bundled scene, with or without
/// `.ron`), any number of `set=PATH=VALUE` overrides (as `tidepool run --set`), in order, and
/// `particles=N`, the scenes' particle budget.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct PageQuery {
    /// The `scene` parameter, if given.
    pub scene: Option<String>,
    /// The `set` parameters, in order.
    pub sets: Vec<String>,
    /// The `particles` parameter: a particle budget for the scenes (`None`: [`WEB_PARTICLES`]).
    pub particles: Option<u64>,
}

/// The particle budget of the web build's scenes when the page asks for none
/// (`?particles=N` asks): the browser steps the fluid on one thread.
pub const WEB_PARTICLES: u64 = 2_000;

impl PageQuery {
    /// Parses a URL's query (`?a=b&c=d`, the leading `?` optional; `+` and `%XX` decoded as
    /// browsers encode them); parameters other than `scene`, `set` and `particles` are
    /// ignored (so is a `particles` that is not a count).
    pub fn parse(search: &str) -> Self {
        let mut q = PageQuery::default();
        for pair in search.trim_start_matches('?').split('&') {
            let (key, value) = pair.split_once('=').unwrap_or((pair, ""));
            match decode(key).as_str() {
                "scene" => q.scene = Some(decode(value)),
                "set" => q.sets.push(decode(value)),
                "particles" => q.particles = decode(value).parse().ok().filter(|&n| n > 0),
                _ => {}
            }
        }
        q
    }

    /// The scene text and file name to open: the asked-for scene, or [`DEFAULT`] with an error
    /// that names the bundled ones when the name is unknown.
    pub fn scene(&self) -> (&'static str, &'static str, Option<String>) {
        let default = (DEFAULT, text(DEFAULT).unwrap_or_default());
        match &self.scene {
            None => (default.0, default.1, None),
            Some(name) => match find(name) {
                Some((file, text)) => (file, text, None),
                None => (
                    default.0,
                    default.1,
                    Some(format!(
                        "no bundled scene `{name}` (there are: {}); opened {DEFAULT}",
                        names().join(", ")
                    )),
                ),
            },
        }
    }
}

/// Percent-decoding of a query component (`+` is a space); bytes that do not form UTF-8 are
/// replaced.
fn decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'+' => out.push(b' '),
            b'%' if i + 2 < b.len() => {
                let hex = |c: u8| (c as char).to_digit(16);
                match (hex(b[i + 1]), hex(b[i + 2])) {
                    (Some(h), Some(l)) => {
                        out.push((h * 16 + l) as u8);
                        i += 2;
                    }
                    _ => out.push(b'%'),
                }
            }
            c => out.push(c),
        }
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_page_address_names_a_scene_and_overrides() {
        let q = PageQuery::parse(
            "?scene=dam_break&set=solver.method%3DDfsph&x=1&set=fluids[0].block.spacing=0.015",
        );
        assert_eq!(q.scene.as_deref(), Some("dam_break"));
        assert_eq!(
            q.sets,
            vec!["solver.method=Dfsph", "fluids[0].block.spacing=0.015"],
            "both overrides, decoded, in order"
        );
        assert_eq!(q.scene().0, "dam_break.ron");
        assert_eq!(q.scene().2, None);
        let q = PageQuery::parse("scene=tap.ron&set=name%3D%22a+b%22");
        assert_eq!(q.scene().0, "tap.ron", "with .ron and without the ?");
        assert_eq!(q.sets, vec!["name=\"a b\""], "+ is a space, %22 a quote");
        let q = PageQuery::parse("?scene=nope");
        let (file, _, error) = q.scene();
        assert_eq!(file, DEFAULT, "an unknown scene opens the default");
        let error = error.expect("an unknown scene is an error");
        assert!(
            error.contains("`nope`") && error.contains("dam_break"),
            "the error names the scene and the bundled ones: {error}"
        );
        assert_eq!(PageQuery::parse(""), PageQuery::default());
        assert_eq!(PageQuery::parse("?particles=4000").particles, Some(4000));
        assert_eq!(
            PageQuery::parse("?particles=many").particles,
            None,
            "not a count: the web's default budget"
        );
        assert_eq!(decode("100%"), "100%", "a lone % stays");
        assert_eq!(
            decode("%zz%41"),
            "%zzA",
            "a bad escape stays, a good one decodes"
        );
        assert_eq!(
            decode("%é"),
            "%é",
            "a % before a multi-byte character stays"
        );
    }

    #[test]
    fn the_bundle_is_the_scene_folder() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/scenes");
        let mut files: Vec<String> = std::fs::read_dir(dir)
            .expect("assets/scenes")
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".ron"))
            .collect();
        files.sort();
        let bundled: Vec<&str> = SCENES.iter().map(|(f, _)| *f).collect();
        assert_eq!(
            bundled, files,
            "src/scene/bundled.rs must list every file of assets/scenes (the web build's scenes)"
        );
        for (file, text) in SCENES {
            if let Err(e) = crate::scene::load_str(text, file, &[]) {
                panic!("bundled {file} does not load: {e}");
            }
        }
        assert!(text(DEFAULT).is_some(), "the default scene is bundled");
        assert_eq!(
            text("pool"),
            text("pool.ron"),
            "a name works with or without .ron"
        );
        assert_eq!(text("nope"), None, "an unknown name is none");
    }
}
