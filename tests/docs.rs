//! The user docs: a README a user reads in minutes, guides that speak of the tool only
//! (no tracker numbers or commit hashes, in them or in the code's comments), and links
//! that lead somewhere.

mod common;

use std::path::PathBuf;

use common::files_under;

fn user_docs() -> Vec<PathBuf> {
    let root = common::root();
    let mut v = vec![root.join("README.md"), root.join("ARCHITECTURE.md")];
    files_under(&root.join("docs/guide"), "md", &mut v);
    files_under(&root.join("docs/reference"), "md", &mut v);
    v
}

/// "issue 12", or a word of 7 to 40 hex digits holding a digit and two letters (a
/// commit hash; a float such as `3.4028235e38` has one), with where it is.
fn development_notes(text: &str) -> Vec<String> {
    let mut found = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let lower = line.to_lowercase();
        let words: Vec<&str> = lower
            .split(|c: char| !c.is_ascii_alphanumeric())
            .filter(|w| !w.is_empty())
            .collect();
        for w in words.windows(2) {
            if w[0] == "issue" && w[1].chars().all(|c| c.is_ascii_digit()) {
                found.push(format!("line {}: '{} {}'", n + 1, w[0], w[1]));
            }
        }
        for w in &words {
            let hex = (7..=40).contains(&w.len())
                && w.chars().all(|c| c.is_ascii_hexdigit())
                && w.chars().any(|c| c.is_ascii_digit())
                && w.chars().filter(|c| c.is_ascii_alphabetic()).count() >= 2;
            if hex {
                found.push(format!("line {}: '{w}'", n + 1));
            }
        }
    }
    found
}

#[test]
fn the_readme_is_short() {
    let text = std::fs::read_to_string(common::root().join("README.md")).unwrap();
    let n = text.lines().count();
    assert!(n <= 300, "README.md has {n} lines (at most 300)");
    // the test command CI runs is in it
    assert!(text.contains("tools/test_all.sh"));
}

#[test]
fn user_docs_and_code_comments_name_no_tracker_numbers_or_commits() {
    let mut files = user_docs();
    files_under(&common::root().join("src"), "rs", &mut files);
    files_under(&common::root().join("shaders"), "wgsl", &mut files);
    let mut bad = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        for note in development_notes(&text) {
            bad.push(format!("{}: {note}", f.display()));
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
    // the scan finds what it looks for
    assert_eq!(development_notes("as in issue 11, see ce9d4b0").len(), 2);
    assert!(
        development_notes("a 0x9e3779b9 constant, 1234567 samples, deadbeef, 3.4028235e38")
            .is_empty()
    );
}

#[test]
fn relative_links_in_the_docs_lead_to_files() {
    let mut missing = Vec::new();
    for f in user_docs() {
        let text = std::fs::read_to_string(&f).unwrap();
        let mut rest = text.as_str();
        while let Some(i) = rest.find("](") {
            rest = &rest[i + 2..];
            let Some(j) = rest.find(')') else { break };
            let link = &rest[..j];
            rest = &rest[j..];
            if link.contains("://") || link.starts_with('#') || link.contains(' ') {
                continue;
            }
            let path = link.split('#').next().unwrap();
            if !f.parent().unwrap().join(path).exists() {
                missing.push(format!("{}: {link}", f.display()));
            }
        }
    }
    assert!(missing.is_empty(), "{}", missing.join("\n"));
}
