//! The documentation cannot drift from the repository or the FMU:
//!
//! - every relative link of `README.md` and `docs/*.md` reaches a file (and,
//!   for `#anchor` links into Markdown, a heading), and every repository
//!   path cited in backticks exists;
//! - the names in the variables tables of the README and
//!   `docs/variables.md` are variables of the one table in
//!   `trms::variables`, and together they cover every input and output;
//! - the `documentation/index.html` inside the packaged FMUs (FMI 2.0 and
//!   3.0) is what the generator writes, carries the model reference of
//!   `docs/model.md`, and says how to choose `model = full`;
//! - every FMU carries the licence texts of the repository in
//!   `documentation/licenses/`, and every crate declares the licence;
//! - words that mean something only inside the team stay out.
//!
//! The Markdown is read with pulldown-cmark (links, images and code spans
//! as the renderer sees them, not by regular expressions); code blocks
//! are commands and output, not citations, and are not checked.

mod archive;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use archive::entry;
use pulldown_cmark::{Event, Options, Parser, Tag, TagEnd};
use trms::config::Config;
use trms::plant::Effect;
use trms::variables::{table, Causality};
use trms_package::{
    documentation, documentation_fmi3, package_fmi3_with_binaries, package_pid_with_binaries,
    package_with_binaries,
};

fn root() -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).to_path_buf()
}

/// README.md and every Markdown page under docs/.
fn pages() -> Vec<PathBuf> {
    let mut pages = vec![root().join("README.md")];
    let mut stack = vec![root().join("docs")];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "md") {
                pages.push(path);
            }
        }
    }
    pages.sort();
    pages
}

/// What a page refers to: link and image targets, and code spans.
#[derive(Default)]
struct References {
    links: Vec<String>,
    code: Vec<String>,
    headings: Vec<String>,
}

fn references(markdown: &str) -> References {
    let mut refs = References::default();
    let mut heading: Option<String> = None;
    for event in Parser::new_ext(markdown, Options::ENABLE_TABLES) {
        match event {
            Event::Start(Tag::Link { dest_url, .. })
            | Event::Start(Tag::Image { dest_url, .. }) => refs.links.push(dest_url.to_string()),
            Event::Start(Tag::Heading { .. }) => heading = Some(String::new()),
            Event::End(TagEnd::Heading(_)) => refs.headings.extend(heading.take()),
            Event::Text(t) => {
                if let Some(h) = heading.as_mut() {
                    h.push_str(&t);
                }
            }
            Event::Code(t) => {
                if let Some(h) = heading.as_mut() {
                    h.push_str(&t);
                }
                refs.code.push(t.to_string());
            }
            _ => {}
        }
    }
    refs
}

/// The anchor a heading gets on GitHub: lower case, punctuation dropped
/// (but `-` and `_`), each space a `-`.
fn slug(heading: &str) -> String {
    heading
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, ' ' | '-' | '_'))
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The top-level entries of the repository a cited path may start with
/// (what is committed: not the build's `target/`, `results/`, `.venv/`).
fn top_level() -> BTreeSet<String> {
    std::fs::read_dir(root())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with('.') && !matches!(n.as_str(), "target" | "results"))
        .collect()
}

/// A code span that names a repository path: no spaces, and its first
/// component is a top-level entry of the repository, followed by `/` (or
/// it is that entry, a file such as `Cargo.toml`).
fn cited_path(code: &str, top: &BTreeSet<String>) -> Option<String> {
    if code.contains(char::is_whitespace) || code.contains("://") || code.contains('*') {
        return None;
    }
    let first = code.split('/').next()?;
    let is_file_at_top = !code.contains('/') && first.contains('.');
    (top.contains(first) && (code.contains('/') || is_file_at_top)).then(|| code.to_string())
}

/// Every problem of `page` (its text `markdown`): missing link targets,
/// missing anchors, missing cited files.
fn problems(page: &Path, markdown: &str, top: &BTreeSet<String>) -> Vec<String> {
    let dir = page.parent().unwrap();
    let refs = references(markdown);
    let mut out = Vec::new();
    for link in &refs.links {
        if link.contains("://") || link.starts_with("mailto:") {
            continue;
        }
        let (file, anchor) = link.split_once('#').unwrap_or((link, ""));
        let target = if file.is_empty() {
            page.to_path_buf()
        } else {
            dir.join(file)
        };
        if !file.is_empty() && !target.exists() {
            out.push(format!("link {link}: {} does not exist", target.display()));
            continue;
        }
        if !anchor.is_empty() && target.extension().is_some_and(|e| e == "md") {
            let text = if file.is_empty() {
                markdown.to_string()
            } else {
                std::fs::read_to_string(&target).unwrap()
            };
            let slugs: Vec<String> = references(&text).headings.iter().map(|h| slug(h)).collect();
            if !slugs.iter().any(|s| s == anchor) {
                out.push(format!(
                    "link {link}: no heading #{anchor} in {}",
                    target.display()
                ));
            }
        }
    }
    for code in &refs.code {
        if let Some(path) = cited_path(code, top) {
            if !root().join(&path).exists() {
                out.push(format!("cited file `{path}` does not exist"));
            }
        }
    }
    out
}

#[test]
fn every_relative_link_and_cited_file_exists() {
    let top = top_level();
    let mut all = Vec::new();
    let mut checked = 0;
    for page in pages() {
        let text = std::fs::read_to_string(&page).unwrap();
        checked += references(&text).links.len();
        for p in problems(&page, &text, &top) {
            all.push(format!("{}: {p}", page.display()));
        }
    }
    assert!(all.is_empty(), "{}", all.join("\n"));
    // The pages do link (a parser that found nothing would pass above).
    assert!(checked > 50, "only {checked} links found");
}

#[test]
fn the_checker_finds_a_missing_file_a_missing_anchor_and_a_missing_citation() {
    let top = top_level();
    let page = root().join("docs/page.md");
    let text = "# A page\n\n[ok](model.md) [gone](nowhere.md) [anchor](model.md#no-such-heading) \
                [here](#a-page) `src/no_such_module.rs` `src/lib.rs` `cargo fmu --ssp`\n";
    let found = problems(&page, text, &top);
    assert_eq!(found.len(), 3, "{found:#?}");
    assert!(found[0].contains("nowhere.md"));
    assert!(found[1].contains("#no-such-heading"));
    assert!(found[2].contains("src/no_such_module.rs"));
}

#[test]
fn github_anchors_are_computed_as_github_does() {
    assert_eq!(slug("8. The bond graph, drawn"), "8-the-bond-graph-drawn");
    assert_eq!(
        slug("The full model in the FMU (model = full)"),
        "the-full-model-in-the-fmu-model--full"
    );
    assert_eq!(slug("The Rust fmi crate"), "the-rust-fmi-crate");
}

/// The backticked names of the `name` column of every table whose header
/// starts `| kind | name |`, with the row's kind.
fn table_names(markdown: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut in_table = false;
    for line in markdown.lines() {
        if line.starts_with("| kind | name |") {
            in_table = true;
            continue;
        }
        if !line.starts_with('|') {
            in_table = false;
            continue;
        }
        if !in_table || line.starts_with("| ---") {
            continue;
        }
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let (kind, names) = (cells[1], cells[2]);
        for name in names.split('`').skip(1).step_by(2) {
            out.push((kind.to_string(), name.to_string()));
        }
    }
    out
}

#[test]
fn the_variables_tables_name_real_variables_and_cover_every_input_and_output() {
    let variables = table();
    let known: BTreeSet<&str> = variables.iter().map(|v| v.name.as_str()).collect();
    let interface: BTreeSet<&str> = variables
        .iter()
        .filter(|v| matches!(v.causality, Causality::Input | Causality::Output))
        .map(|v| v.name.as_str())
        .collect();
    for page in ["README.md", "docs/variables.md"] {
        let text = std::fs::read_to_string(root().join(page)).unwrap();
        let rows = table_names(&text);
        assert!(!rows.is_empty(), "{page}: no variables table");
        let named: BTreeSet<&str> = rows.iter().map(|(_, n)| n.as_str()).collect();
        let unknown: Vec<_> = named.difference(&known).collect();
        assert!(
            unknown.is_empty(),
            "{page} names no such variables: {unknown:?}"
        );
        let missing: Vec<_> = interface.difference(&named).collect();
        assert!(missing.is_empty(), "{page} leaves out {missing:?}");
        for (kind, name) in &rows {
            let v = variables.iter().find(|v| v.name == *name).unwrap();
            let declared = match v.causality {
                Causality::CalculatedParameter => "calculated parameter",
                c => c.name(),
            };
            assert!(
                kind.starts_with(declared),
                "{page}: `{name}` is listed as {kind} but declared {declared}"
            );
        }
    }
    // The effects table of docs/variables.md: one row per switch.
    let text = std::fs::read_to_string(root().join("docs/variables.md")).unwrap();
    for e in Effect::ALL {
        assert!(
            text.contains(&format!("| `{}` |", e.id()))
                && known.contains(format!("{}.enabled", e.id()).as_str()),
            "effect {} missing from docs/variables.md",
            e.id()
        );
    }
}

/// Packages the three FMUs (TRMS.fmu, TRMS_PID.fmu, TRMS-fmi3.fmu)
/// around a stand-in library in a temporary directory.
fn packaged() -> (tempfile::TempDir, PathBuf, PathBuf, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let lib = dir.path().join("libtrms.so");
    std::fs::write(&lib, b"\x7fELF\x02 stand-in").unwrap();
    let platform = trms_package::host_platform().unwrap();
    let trms = dir.path().join("TRMS.fmu");
    let pid = dir.path().join("TRMS_PID.fmu");
    package_with_binaries(&Config::default(), platform, &lib, &[], &trms).unwrap();
    package_pid_with_binaries(platform, &lib, &[], &pid).unwrap();
    let fmi3 = dir.path().join("TRMS-fmi3.fmu");
    package_fmi3_with_binaries(&Config::default(), platform, "x86_64", &lib, &[], &fmi3).unwrap();
    (dir, trms, pid, fmi3)
}

/// What the FMU's page must hold whatever the generator does: the model
/// reference's sections 1 to 6 (their headings, read from docs/model.md
/// here), how to choose the full model, every variable.
fn check_page(html: &str) {
    let model = std::fs::read_to_string(root().join("docs/model.md")).unwrap();
    let headings: Vec<&str> = model
        .lines()
        .filter_map(|l| l.strip_prefix("## "))
        .filter(|h| h.chars().next().is_some_and(|c| ('1'..='6').contains(&c)))
        .collect();
    assert_eq!(headings.len(), 6, "{headings:?}");
    for h in headings {
        let h = h.replace('&', "&amp;");
        assert!(html.contains(&h), "the FMU's page lacks the section {h:?}");
    }
    assert!(html.contains("<code>model = full</code>"));
    assert!(html.contains("p_θ_dot") || html.contains("p_\u{3b8}_dot"));
    assert!(!html.contains("{{"), "a placeholder left unfilled");
    for v in table() {
        let cell = format!(
            "<td><code>{}</code></td>",
            v.name.replace('<', "&lt;").replace('>', "&gt;")
        );
        assert!(html.contains(&cell), "{} undocumented", v.name);
    }
}

#[test]
fn the_documentation_inside_the_fmu_is_the_generators_and_carries_the_model_reference() {
    let (_dir, trms, _, fmi3) = packaged();
    for (fmu, page) in [
        (trms, documentation as fn(&Config) -> String),
        (fmi3, documentation_fmi3),
    ] {
        let mut archive = zip::ZipArchive::new(std::fs::File::open(&fmu).unwrap()).unwrap();
        let html = String::from_utf8(entry(&mut archive, "documentation/index.html")).unwrap();
        assert_eq!(html, page(&Config::default()));
        check_page(&html);
    }
}

/// The FMU `cargo fmu` built (./test.sh builds it before the tests; a
/// plain `cargo test` on a fresh clone has none, and says so): its page is
/// what the generator writes for the configuration it carries.
#[test]
fn the_built_fmu_carries_the_page_the_generator_writes() {
    for (out, page) in [
        (
            trms_package::DEFAULT_OUT,
            documentation as fn(&Config) -> String,
        ),
        (trms_package::DEFAULT_FMI3_OUT, documentation_fmi3),
    ] {
        let path = root().join(out);
        if !path.exists() {
            eprintln!(
                "{} not built (cargo fmu): nothing to compare",
                path.display()
            );
            continue;
        }
        let mut archive = zip::ZipArchive::new(std::fs::File::open(&path).unwrap()).unwrap();
        let config = String::from_utf8(entry(&mut archive, "resources/config.toml")).unwrap();
        let config = Config::parse(&config, "resources/config.toml").unwrap();
        let html = String::from_utf8(entry(&mut archive, "documentation/index.html")).unwrap();
        assert!(
            html == page(&config),
            "{}: documentation/index.html differs from the generator's: rebuild it with cargo fmu",
            path.display()
        );
        check_page(&html);
    }
}

#[test]
fn every_fmu_carries_the_repositorys_licences() {
    let mit = std::fs::read(root().join("LICENSE-MIT")).unwrap();
    let apache = std::fs::read(root().join("LICENSE-APACHE")).unwrap();
    assert!(String::from_utf8_lossy(&mit).contains("Permission is hereby granted, free of charge"));
    assert!(String::from_utf8_lossy(&apache).contains("Apache License"));
    assert!(String::from_utf8_lossy(&apache).contains("Version 2.0, January 2004"));
    let (_dir, trms, pid, fmi3) = packaged();
    for fmu in [trms, pid, fmi3] {
        let mut archive = zip::ZipArchive::new(std::fs::File::open(&fmu).unwrap()).unwrap();
        assert_eq!(
            entry(&mut archive, "documentation/licenses/LICENSE-MIT.txt"),
            mit
        );
        assert_eq!(
            entry(&mut archive, "documentation/licenses/LICENSE-APACHE.txt"),
            apache
        );
    }
}

#[test]
fn every_crate_declares_the_licence_and_a_description() {
    for manifest in [
        "Cargo.toml",
        "tools/Cargo.toml",
        "fmu/Cargo.toml",
        "tests/Cargo.toml",
        "benches/Cargo.toml",
    ] {
        let text = std::fs::read_to_string(root().join(manifest)).unwrap();
        let value: toml::Value = toml::from_str(&text).unwrap();
        let package = &value["package"];
        assert_eq!(
            package.get("license").and_then(|l| l.as_str()),
            Some("MIT OR Apache-2.0"),
            "{manifest}"
        );
        for key in ["description", "readme", "keywords"] {
            assert!(package.get(key).is_some(), "{manifest} has no {key}");
        }
        let readme = package["readme"].as_str().unwrap();
        let dir = root().join(manifest).parent().unwrap().to_path_buf();
        assert!(
            dir.join(readme).exists(),
            "{manifest}: readme {readme} missing"
        );
    }
}

#[test]
fn no_word_that_means_something_only_inside_the_team() {
    let banned = [
        "seed paper",
        "the seed's",
        "of the seed",
        "seed 00",
        "seeds/",
    ];
    for page in pages() {
        let text = std::fs::read_to_string(&page).unwrap().to_lowercase();
        for word in banned {
            assert!(!text.contains(word), "{}: says {word:?}", page.display());
        }
        let issue = text
            .match_indices("issue ")
            .any(|(i, m)| text[i + m.len()..].starts_with(|c: char| c.is_ascii_digit()));
        assert!(!issue, "{}: cites an issue number", page.display());
    }
    // The FMU's page as the packaging writes it: its template and the
    // model reference (the variables' descriptions come from the
    // variables table and are checked with the model description).
    let template = std::fs::read_to_string(root().join("fmu/index.html")).unwrap();
    for text in [template, trms_package::model_reference_html()] {
        let text = text.to_lowercase();
        for word in banned {
            assert!(!text.contains(word), "the FMU's page says {word:?}");
        }
    }
    let pid = trms_package::pid_documentation().to_lowercase();
    let pid_text = &pid[..pid.find("<h2>variables</h2>").unwrap_or(pid.len())];
    for word in banned {
        assert!(!pid_text.contains(word), "the PID FMU's page says {word:?}");
    }
}

/// The `<title>` texts of a Graphviz SVG (one per graph, cluster, node
/// and edge), unescaped, sorted.
fn svg_titles(svg: &str) -> Vec<String> {
    let mut titles: Vec<String> = svg
        .split("<title>")
        .skip(1)
        .map(|rest| {
            rest[..rest.find("</title>").unwrap()]
                .replace("&#45;", "-")
                .replace("&gt;", ">")
                .replace("&lt;", "<")
                .replace("&amp;", "&")
        })
        .collect();
    titles.sort();
    titles
}

/// The committed renders of the full TRMS are those of today's graph:
/// Graphviz titles every cluster, node and edge, so the SVGs must hold
/// exactly the sub-models, elements and bonds of `FullTrms` (derived
/// here from the graph itself, not from the DOT text). Rendering is not
/// tested (no Graphviz needed); a changed graph needs a new render
/// (commands in docs/model.md section 8).
#[test]
fn the_committed_bond_graph_pictures_show_the_full_trms_as_it_is() {
    use trms::bond_graph::trms::{FullTrms, PadValues};
    let plant = Config::default().plant().unwrap();
    let full = FullTrms::new(plant.parameters(), plant.effects(), PadValues::default()).unwrap();
    let g = full.equations().graph();
    let name = |e: usize| g.elements()[e].name.clone();
    let group = |e: usize| {
        let n = name(e);
        n.split_once('.').map_or(n.clone(), |(p, _)| p.to_string())
    };

    let mut expected = vec!["bond_graph".to_string()];
    let sub_models: BTreeSet<String> = (0..g.elements().len()).map(group).collect();
    expected.extend(sub_models.iter().map(|s| format!("cluster_{s}")));
    expected.extend((0..g.elements().len()).map(name));
    expected.extend(
        g.bonds()
            .iter()
            .map(|b| format!("{}->{}", name(b.from), name(b.to))),
    );
    expected.sort();
    let svg =
        std::fs::read_to_string(root().join("docs/figures/bond_graph_full_trms.svg")).unwrap();
    assert_eq!(
        svg_titles(&svg),
        expected,
        "bond_graph_full_trms.svg is stale: render it anew"
    );
    assert_eq!(sub_models.len(), 9, "{sub_models:?}");

    let mut expected = vec!["word_bond_graph".to_string()];
    expected.extend(sub_models.iter().cloned());
    let links: BTreeSet<String> = g
        .bonds()
        .iter()
        .filter(|b| group(b.from) != group(b.to))
        .map(|b| format!("{}->{}", group(b.from), group(b.to)))
        .collect();
    expected.extend(links);
    expected.sort();
    let svg = std::fs::read_to_string(root().join("docs/figures/bond_graph_words.svg")).unwrap();
    assert_eq!(
        svg_titles(&svg),
        expected,
        "bond_graph_words.svg is stale: render it anew"
    );
}
