//! Every relative link and image in the README and `docs/*.md` names a file that exists (a
//! plot moved or renamed would otherwise leave a broken image on the page).

use std::path::{Path, PathBuf};

/// The relative targets of `[text](target)` and `![alt](target)` in `markdown`, without their
/// `#anchor` (web addresses and same-page anchors left out).
fn relative_links(markdown: &str) -> Vec<String> {
    let mut links = Vec::new();
    let mut rest = markdown;
    while let Some(at) = rest.find("](") {
        rest = &rest[at + 2..];
        let Some(end) = rest.find(')') else { break };
        let target = rest[..end].split('#').next().unwrap_or("").trim();
        if !target.is_empty() && !target.contains("://") && !target.starts_with("mailto:") {
            links.push(target.to_owned());
        }
        rest = &rest[end..];
    }
    links
}

#[test]
fn the_docs_link_only_to_files_that_exist() {
    let mut pages: Vec<PathBuf> = vec![PathBuf::from("README.md")];
    for entry in std::fs::read_dir("docs").unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "md") {
            pages.push(path);
        }
    }
    assert!(pages.len() > 5, "{pages:?}");
    let mut missing = Vec::new();
    let mut checked = 0;
    for page in &pages {
        let text = std::fs::read_to_string(page).unwrap();
        let dir = page.parent().unwrap_or(Path::new("."));
        for link in relative_links(&text) {
            checked += 1;
            if !dir.join(&link).exists() {
                missing.push(format!("{} -> {link}", page.display()));
            }
        }
    }
    assert!(
        checked > 20,
        "only {checked} links found: the parser is wrong"
    );
    assert!(missing.is_empty(), "broken links:\n{}", missing.join("\n"));
}

#[test]
fn links_are_read_with_their_anchors_and_web_addresses_left_out() {
    let text = "see [a](docs/a.md#part), ![plot](scale/p.png) and [web](https://x.org/y) or \
                [here](#top).";
    assert_eq!(relative_links(text), ["docs/a.md", "scale/p.png"]);
}
