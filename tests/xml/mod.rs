//! A minimal reader of the generated model descriptions for the tests:
//! every element with its attribute map and its path from the root, parsed
//! with quick-xml (not with the writer's code). Shared by the FMI 2.0 and
//! FMI 3.0 description tests.
#![allow(dead_code)]

use std::collections::BTreeMap;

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
