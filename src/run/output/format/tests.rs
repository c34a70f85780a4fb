//! The table held against `docs/result-format.md` (every variable and dimension, both
//! ways) and against itself (sources, dimensions and `output.fields` agree).

use super::*;
use std::collections::BTreeMap;

const DOC: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/result-format.md");

/// The backquoted pieces of a Markdown cell.
fn quoted(cell: &str) -> Vec<&str> {
    cell.split('`').skip(1).step_by(2).collect()
}

/// The table rows (cells) of the section of `doc` whose heading starts with `title`.
fn rows<'a>(doc: &'a str, title: &str) -> Vec<Vec<&'a str>> {
    let start = doc
        .find(&format!("\n## {title}"))
        .unwrap_or_else(|| panic!("no section '{title}' in {DOC}"));
    let body = &doc[start + 4..];
    let body = &body[..body.find("\n## ").unwrap_or(body.len())];
    body.lines()
        .filter(|l| l.starts_with('|') && !l.starts_with("|---"))
        .skip(1)
        .map(|l| l.trim_matches('|').split(" | ").map(str::trim).collect())
        .collect()
}

/// One documented variable: dims, type, units, the attributes its `what` names.
#[derive(Debug)]
struct Documented {
    dims: Vec<String>,
    kind: String,
    units: Option<String>,
    attrs: Vec<(String, String)>,
}

fn documented() -> BTreeMap<String, Documented> {
    let doc = std::fs::read_to_string(DOC).expect("docs/result-format.md");
    let mut out = BTreeMap::new();
    for section in ["Mesh", "Scalar series", "Field frames", "Break events"] {
        for cells in rows(&doc, section) {
            assert!(
                cells.len() >= 5,
                "{section}: a row of {} cells: {cells:?}",
                cells.len()
            );
            let dims = match cells[1] {
                "()" => Vec::new(),
                d => quoted(d).concat().split(", ").map(str::to_string).collect(),
            };
            let what = cells[4..].join(" | ");
            let attrs = quoted(&what)
                .into_iter()
                .filter_map(|q| q.split_once(" = "))
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect::<Vec<_>>();
            for name in quoted(cells[0]) {
                let d = Documented {
                    dims: dims.clone(),
                    kind: cells[2].to_string(),
                    units: Some(cells[3].to_string()).filter(|u| !u.is_empty()),
                    attrs: attrs.clone(),
                };
                assert!(
                    out.insert(name.to_string(), d).is_none(),
                    "{name} twice in {DOC}"
                );
            }
        }
    }
    out
}

#[test]
fn every_variable_of_the_table_is_documented_as_declared_and_back() {
    let doc = documented();
    let mut wrong = Vec::new();
    for v in VARIABLES {
        let Some(d) = doc.get(v.name) else {
            wrong.push(format!("{}: in format/table.rs, not in {DOC}", v.name));
            continue;
        };
        if d.dims != v.dims {
            wrong.push(format!(
                "{}: dims {:?} documented, {:?} declared",
                v.name, d.dims, v.dims
            ));
        }
        if d.kind != v.kind.doc_name() {
            wrong.push(format!(
                "{}: type {} documented, {} declared",
                v.name,
                d.kind,
                v.kind.doc_name()
            ));
        }
        if d.units.as_deref() != v.units {
            wrong.push(format!(
                "{}: units {:?} documented, {:?} declared",
                v.name, d.units, v.units
            ));
        }
        let attrs = v.all_attrs();
        for (k, val) in &d.attrs {
            match attrs.iter().find(|(a, _)| a == k) {
                Some((_, a)) if a.doc_text() == *val => {}
                Some((_, a)) => wrong.push(format!(
                    "{}: {k} = {val} documented, {} declared",
                    v.name,
                    a.doc_text()
                )),
                None => wrong.push(format!("{}: {k} documented, not declared", v.name)),
            }
        }
    }
    for name in doc.keys() {
        if !VARIABLES.iter().any(|v| v.name == name) {
            wrong.push(format!("{name}: in {DOC}, not in format/table.rs"));
        }
    }
    assert!(
        wrong.is_empty(),
        "result.nc's table and its documentation differ:\n{}",
        wrong.join("\n")
    );
}

#[test]
fn every_dimension_is_documented_and_back() {
    let doc = std::fs::read_to_string(DOC).expect("docs/result-format.md");
    let documented: Vec<(String, bool)> = rows(&doc, "Dimensions")
        .iter()
        .map(|c| (quoted(c[0]).concat(), c[1] == "unlimited"))
        .collect();
    let declared: Vec<(String, bool)> = DIMENSIONS
        .iter()
        .map(|(n, l)| (n.to_string(), *l == Len::Unlimited))
        .collect();
    assert_eq!(documented, declared);
    // and every variable's dimensions are declared ones
    for v in VARIABLES {
        for d in v.dims {
            assert!(
                DIMENSIONS.iter().any(|(n, _)| n == d),
                "{}: dimension {d}",
                v.name
            );
        }
    }
}

#[test]
fn the_table_is_consistent() {
    let mut names = std::collections::BTreeSet::new();
    for v in VARIABLES {
        assert!(names.insert(v.name), "{} twice", v.name);
        // the source agrees with the dimensions
        let ok = match v.source {
            Source::Topology => v.dims.is_empty(),
            Source::Static(_) => !v.dims.is_empty() && !v.dims.contains(&"time"),
            Source::Series(_) => v.dims == ["series_time"],
            Source::Event(_) => v.dims == ["event"],
            Source::FrameScalar(_) => v.dims == ["time"],
            Source::Field(_) => v.dims.len() == 2 && v.dims[0] == "time",
        };
        assert!(ok, "{}: source and dims {:?} disagree", v.name, v.dims);
        // only frame fields are selected by output.fields, by a known name
        match (v.field, v.source) {
            (Some(f), Source::Field(_)) => {
                assert!(
                    crate::setup::case::FIELD_NAMES.contains(&f),
                    "{}: {f}",
                    v.name
                )
            }
            (None, Source::Field(_)) => panic!("{}: a field without its fields entry", v.name),
            (Some(_), _) => panic!("{}: only frame fields are selected", v.name),
            (None, _) => {}
        }
    }
    // every output.fields name selects at least one variable
    for f in crate::setup::case::FIELD_NAMES {
        assert!(
            VARIABLES.iter().any(|v| v.field == Some(f)),
            "{f} selects nothing"
        );
    }
}

/// A row that disagrees with the documentation is named: the check can fail.
#[test]
fn a_wrong_row_is_named() {
    let doc = documented();
    let d = &doc["axial_stress"];
    assert_eq!(d.units.as_deref(), Some("Pa"));
    let v = VARIABLES
        .iter()
        .find(|v| v.name == "frame_kind")
        .expect("frame_kind");
    let flags = doc["frame_kind"]
        .attrs
        .iter()
        .find(|(k, _)| k == "flag_masks")
        .expect("documented");
    let declared = v.all_attrs();
    let (_, a) = declared
        .iter()
        .find(|(k, _)| *k == "flag_masks")
        .expect("declared");
    assert_eq!(a.doc_text(), flags.1);
    assert_ne!(Attr::I32s(&[1, 2, 4]).doc_text(), flags.1);
}
