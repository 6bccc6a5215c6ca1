//! The docs stay true to the tree: every `rust` block in README.md and docs/*.md is a copy of
//! lines of an example under examples/ (which `cargo test` builds), every example says what it
//! shows in its first line, and every relative link in them names a file that exists.

use std::path::Path;

/// `text` with each line trimmed and blank lines dropped.
fn lines(text: &str) -> Vec<String> {
    text.lines()
        .map(|l| l.trim().to_string())
        .filter(|l| !l.is_empty())
        .collect()
}

/// README.md and the reference docs under docs/ (not the journal), as (path, text).
fn docs(root: &Path) -> Vec<(std::path::PathBuf, String)> {
    let mut paths = vec![root.join("README.md")];
    paths.extend(
        std::fs::read_dir(root.join("docs"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "md")),
    );
    paths
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            (p, text)
        })
        .collect()
}

#[test]
fn relative_links_in_the_docs_name_files_that_exist() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut links = 0;
    for (path, text) in docs(root) {
        let dir = path.parent().unwrap();
        let mut rest = text.as_str();
        while let Some(at) = rest.find("](") {
            rest = &rest[at + 2..];
            let Some(end) = rest.find(')') else { break };
            let target = &rest[..end];
            rest = &rest[end..];
            if target.contains("://") || target.starts_with('#') || target.contains(' ') {
                continue;
            }
            let file = target.split('#').next().unwrap();
            links += 1;
            assert!(
                dir.join(file).exists(),
                "{}: the link to {target} names no file",
                path.display()
            );
        }
    }
    assert!(links >= 20, "only {links} relative links found in the docs");
}

#[test]
fn rust_blocks_in_the_docs_are_copies_of_examples() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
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
    let mut readme_blocks = 0;
    for (path, text) in docs(root) {
        let mut rest = text.as_str();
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
                "{}: rust block {blocks} is not a copy of lines of any example:\n{}",
                path.display(),
                block.join("\n")
            );
            if path.ends_with("README.md") {
                readme_blocks += 1;
            }
        }
    }
    assert!(blocks >= 2, "{blocks} rust blocks in the docs");
    assert!(
        readme_blocks >= 1,
        "the README shows the plugin in a rust block"
    );
    for (path, ex) in &examples {
        assert!(
            ex.first()
                .is_some_and(|l| l.starts_with("//! ") && l.len() > 30),
            "{path}: the first line says what the example shows"
        );
    }
}
