//! The README's code stays compiled code: every `rust` block in README.md is a copy of lines
//! of an example under examples/ (which `cargo test` builds), and every example says what it
//! shows in its first line.

use std::path::Path;

/// `text` with each line trimmed and blank lines dropped.
fn lines(text: &str) -> Vec<String> {
    text.lines()
        .map(|l| l.trim().to_string())
        .filter(|l| !l.is_empty())
        .collect()
}

#[test]
fn readme_rust_blocks_are_copies_of_examples() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let examples: Vec<(String, Vec<String>)> = std::fs::read_dir(root.join("examples"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "rs"))
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            (p.display().to_string(), lines(&text))
        })
        .collect();
    assert!(examples.len() >= 6, "{} examples", examples.len());
    let mut blocks = 0;
    let mut rest = readme.as_str();
    while let Some(start) = rest.find("```rust") {
        let body = &rest[start..];
        let body = &body[body.find('\n').unwrap() + 1..];
        let end = body.find("```").expect("a closed code block");
        let block = lines(&body[..end]);
        rest = &body[end + 3..];
        blocks += 1;
        let found = examples
            .iter()
            .any(|(_, ex)| ex.windows(block.len()).any(|w| w == block.as_slice()));
        assert!(
            found,
            "README block {blocks} is not a copy of lines of any example:\n{}",
            block.join("\n")
        );
    }
    assert!(blocks >= 1, "the README shows the plugin in a rust block");
    for (path, ex) in &examples {
        assert!(
            ex.first()
                .is_some_and(|l| l.starts_with("//! ") && l.len() > 30),
            "{path}: the first line says what the example shows"
        );
    }
}
