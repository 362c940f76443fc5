//! A minimal reader of the generated model descriptions for the tests:
//! every element with its attribute map and its path from the root, parsed
//! with quick-xml (not with the writer's code). Shared by the FMI 2.0 and
//! FMI 3.0 description tests.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::Path;

use quick_xml::events::Event;
use quick_xml::Reader;

/// An element with its attributes, and its parent chain.
#[derive(Debug, Clone)]
pub struct Element {
    /// The element names from the root to this element.
    pub path: Vec<String>,
    /// The attributes, unescaped.
    pub attributes: BTreeMap<String, String>,
}

fn element(stack: &[String], e: &quick_xml::events::BytesStart) -> Element {
    let name = String::from_utf8(e.name().as_ref().to_vec()).unwrap();
    let mut attributes = BTreeMap::new();
    for a in e.attributes() {
        let a = a.expect("well-formed attribute");
        let key = String::from_utf8(a.key.as_ref().to_vec()).unwrap();
        let value = a.unescape_value().unwrap().into_owned();
        assert!(
            attributes.insert(key, value).is_none(),
            "duplicate attribute"
        );
    }
    let mut path = stack.to_vec();
    path.push(name);
    Element { path, attributes }
}

/// Every element of `text` in document order (well-formed, balanced,
/// no duplicate attribute, else the test fails).
pub fn parse(text: &str) -> Vec<Element> {
    let mut reader = Reader::from_str(text);
    let mut stack: Vec<String> = Vec::new();
    let mut out = Vec::new();
    loop {
        match reader.read_event().expect("well-formed XML") {
            Event::Start(e) => {
                let element = element(&stack, &e);
                stack.push(element.path.last().cloned().unwrap_or_default());
                out.push(element);
            }
            Event::Empty(e) => out.push(element(&stack, &e)),
            Event::End(_) => {
                stack.pop();
            }
            Event::Eof => break,
            _ => {}
        }
    }
    assert!(stack.is_empty(), "unbalanced XML");
    out
}

/// Whether the element sits at path `p`.
pub fn path_is(e: &Element, p: &[&str]) -> bool {
    e.path.len() == p.len() && e.path.iter().zip(p).all(|(a, b)| a == b)
}

/// Asserts that the committed file `name` under `modelDescription/` is
/// `text`, the generator's output; with `TRMS_BLESS` set, writes it
/// first (`test` names the test target that regenerates it).
pub fn assert_committed(name: &str, text: &str, test: &str) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../modelDescription")
        .join(name);
    if std::env::var_os("TRMS_BLESS").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, text).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == text,
        "modelDescription/{name} differs from the generator: \
         regenerate it with `TRMS_BLESS=1 cargo test --test {test}` and review the diff"
    );
}
