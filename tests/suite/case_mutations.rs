//! Random mutations of the shipped case files (issue "Users' tools and data safety", part
//! 4): deleted, duplicated and swapped lines, values replaced by wrong types, huge, tiny,
//! negative and non-finite numbers, junk and unicode, renamed keys, truncated files. None
//! may panic, and each must give either a valid case or an error `FILE:LINE: key reason`
//! whose line is a line of the mutated text. A valid mutant is meshed too when its mesh is
//! small (the mesher must not panic on any geometry the loader accepts, nor ask for more
//! memory than the machine has: it found a thin 1e12 m specimen that asked for 26 GB at a
//! coarse h, now refused by the mesher's extent check, `MeshError::TooManyCells`).
//!
//! The mutations come from a seeded generator, so a failure names its seed and mutation
//! and is reproduced by that seed; `FDEM_MUTATIONS=N` runs N mutants per case file instead
//! of the default (a longer, documented run: `FDEM_MUTATIONS=20000 cargo nextest run
//! --release -E 'test(case_mutations)'`).

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

use fdem::setup::case::{Case, CaseError};
use fdem::setup::mesh::mesh_geometry;

/// Mutants per case file in the test command.
const DEFAULT_MUTANTS: usize = 400;

/// Valid mutants are meshed with at most about this many triangles.
const MESH_LIMIT: f64 = 4000.0;

/// xorshift64*: small, seeded, reproducible.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Values a user (or a broken script) can put after `=`.
const VALUES: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "+nan",
    "1e308",
    "-1e308",
    "1e-308",
    "5e-324",
    "0",
    "0.0",
    "-0.0",
    "-1",
    "-1e-3",
    "1e-12",
    "1e12",
    "18446744073709551616",
    "9223372036854775807",
    "\"text\"",
    "\"\"",
    "\"ünïcödé 日本 🪨\"",
    "true",
    "[]",
    "[1, 2]",
    "[nan, nan]",
    "[1e308, -1e308]",
    "{ a = 1 }",
    "1979-05-27",
    "'''multi\nline'''",
    "",
    "=",
    "\"\\u0000\"",
];

/// Junk inserted at random places.
const JUNK: &[&str] = &[
    "ü", "日", "🪨", "\u{0}", "\t", "[", "]", "=", "\"", "#", "\n", "[[", "\r\n", "\\",
];

/// One mutation of `text`; returns the mutant and a short description.
fn mutate(text: &str, rng: &mut Rng) -> (String, String) {
    let lines: Vec<&str> = text.lines().collect();
    let n = lines.len();
    let has_eq = lines.iter().any(|l| l.contains('='));
    let kind = match rng.below(8) {
        // line mutations need lines, value and key mutations a line with `=`
        0 | 3 | 4 if n == 0 => 7,
        1 | 2 | 5 if !has_eq => 7,
        k => k,
    };
    match kind {
        0 => {
            let k = rng.below(n);
            let mut l = lines.clone();
            l.remove(k);
            (l.join("\n"), format!("delete line {}", k + 1))
        }
        1 | 2 => {
            // a value replaced: pick a line with `=`
            let with_eq: Vec<usize> = (0..n).filter(|&i| lines[i].contains('=')).collect();
            let k = with_eq[rng.below(with_eq.len())];
            let v = VALUES[rng.below(VALUES.len())];
            let key = lines[k].split('=').next().unwrap_or("");
            let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
            l[k] = format!("{key}= {v}");
            (l.join("\n"), format!("line {}: value -> {v:?}", k + 1))
        }
        3 => {
            let k = rng.below(n);
            let mut l = lines.clone();
            l.insert(k, lines[k]);
            (l.join("\n"), format!("duplicate line {}", k + 1))
        }
        4 => {
            let (a, b) = (rng.below(n), rng.below(n));
            let mut l = lines.clone();
            l.swap(a, b);
            (l.join("\n"), format!("swap lines {} and {}", a + 1, b + 1))
        }
        5 => {
            // a key renamed: a character inserted into the part before `=`
            let with_eq: Vec<usize> = (0..n).filter(|&i| lines[i].contains('=')).collect();
            let k = with_eq[rng.below(with_eq.len())];
            let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
            let at = l[k].find('=').unwrap_or(0) / 2;
            let at = (0..=at)
                .rev()
                .find(|&i| l[k].is_char_boundary(i))
                .unwrap_or(0);
            l[k].insert(at, 'x');
            (l.join("\n"), format!("rename the key of line {}", k + 1))
        }
        6 => {
            let cut = rng.below(text.len() + 1);
            let cut = (0..=cut)
                .rev()
                .find(|&i| text.is_char_boundary(i))
                .unwrap_or(0);
            (text[..cut].to_string(), format!("truncate at byte {cut}"))
        }
        _ => {
            let at = rng.below(text.len() + 1);
            let at = (0..=at)
                .rev()
                .find(|&i| text.is_char_boundary(i))
                .unwrap_or(0);
            let j = JUNK[rng.below(JUNK.len())];
            let mut t = text.to_string();
            t.insert_str(at, j);
            (t, format!("insert {j:?} at byte {at}"))
        }
    }
}

/// The error's line number, when the message has the form `ORIGIN:LINE: rest`.
fn error_line(message: &str, origin: &str) -> Option<usize> {
    let rest = message.strip_prefix(origin)?.strip_prefix(':')?;
    let (line, rest) = rest.split_once(": ")?;
    if rest.trim().is_empty() {
        return None;
    }
    line.parse().ok()
}

/// Estimated triangles of a case's mesh (area / (0.43 h^2), an equilateral mesh).
fn estimated_triangles(case: &Case) -> f64 {
    let g = &case.geometry;
    let h = case.mesh.element_size;
    let area = match (g.radius, g.width, g.height, &g.outline_vertices) {
        (Some(r), _, _, _) => std::f64::consts::PI * r * r,
        (None, Some(w), Some(ht), _) => w * ht,
        (None, _, _, Some(outline)) => fdem::setup::plane::signed_area(outline).abs(),
        _ => f64::INFINITY,
    };
    area / (0.433 * h * h)
}

fn mutants_per_file() -> usize {
    std::env::var("FDEM_MUTATIONS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(DEFAULT_MUTANTS)
}

#[test]
fn mutated_case_files_never_panic_and_name_file_line_and_key() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let files = [
        "ucs",
        "brazilian",
        "single_flaw",
        "double_flaw",
        "gallery/borehole",
        "gallery/en_echelon",
        "gallery/curved_flaw",
        "gallery/layered",
        "gallery/inclusion_gmsh",
        "../tests/cases/polygon",
    ]
    .map(|n| root.join("cases").join(format!("{n}.toml")));
    let origin = "mutant.toml";
    // FDEM_MUTATIONS_VERBOSE=1: each valid mutant named before it is meshed (to find one
    // that aborts the process, which no catch_unwind sees)
    let verbose = std::env::var_os("FDEM_MUTATIONS_VERBOSE").is_some();
    let (mut valid, mut refused, mut meshed) = (0usize, 0usize, 0usize);
    let mut failures = Vec::new();
    for (f, path) in files.iter().enumerate() {
        let text = std::fs::read_to_string(path).expect("a shipped case");
        for i in 0..mutants_per_file() {
            let seed = 0x9e37_79b9_7f4a_7c15_u64 ^ ((f as u64) << 32 | i as u64);
            let mut rng = Rng(seed | 1);
            // one to three mutations on top of each other
            let mut mutant = text.clone();
            let mut what = Vec::new();
            for _ in 0..1 + rng.below(3) {
                let (m, d) = mutate(&mutant, &mut rng);
                mutant = m;
                what.push(d);
            }
            let tag = format!("{} seed {seed:#x}: {}", path.display(), what.join("; "));
            let parsed = catch_unwind(AssertUnwindSafe(|| Case::from_toml_str(&mutant, origin)));
            match parsed {
                Err(_) => failures.push(format!("{tag}: the loader panicked")),
                Ok(Err(e)) => {
                    refused += 1;
                    let message = e.to_string();
                    let lines = mutant.lines().count().max(1);
                    match error_line(&message, origin) {
                        Some(l) if (1..=lines + 1).contains(&l) => {}
                        _ => failures.push(format!("{tag}: malformed error {message:?}")),
                    }
                    if let CaseError::Invalid { key, .. } | CaseError::Schema { key, .. } = &e {
                        if key.trim().is_empty() {
                            failures.push(format!("{tag}: no key in {message:?}"));
                        }
                    }
                }
                Ok(Ok(mut case)) if case.mesh.file.is_some() => {
                    // a Gmsh mesh: read from the shipped case's folder, refused or not,
                    // never a panic
                    valid += 1;
                    let read = catch_unwind(AssertUnwindSafe(|| {
                        fdem::setup::gmsh::complete(&mut case, path).map(|_| ())
                    }));
                    match read {
                        Err(_) => failures.push(format!("{tag}: the mesh reader panicked")),
                        Ok(_) => meshed += 1,
                    }
                }
                Ok(Ok(case)) => {
                    valid += 1;
                    let n = estimated_triangles(&case);
                    if n.is_finite() {
                        // meshed at a coarser h where the case's would be too many
                        // triangles for a test (the geometry is what is tested)
                        let h = case.mesh.element_size * (n / MESH_LIMIT).max(1.0).sqrt();
                        if verbose {
                            eprintln!("meshing at h = {h:e}: {tag}");
                        }
                        let m = catch_unwind(AssertUnwindSafe(|| {
                            mesh_geometry(&case.geometry, h).map(|_| ())
                        }));
                        match m {
                            Err(_) => failures.push(format!("{tag}: the mesher panicked")),
                            Ok(_) => meshed += 1,
                        }
                    }
                }
            }
        }
    }
    eprintln!("{valid} valid mutants ({meshed} meshed), {refused} refused");
    assert!(
        failures.is_empty(),
        "{} of {} mutants failed:\n{}",
        failures.len(),
        valid + refused,
        failures.join("\n")
    );
    // the mutations must reach both outcomes, or the test tests nothing
    assert!(refused > 0 && valid > 0, "valid {valid}, refused {refused}");
}

#[test]
fn error_line_reads_the_documented_form() {
    assert_eq!(
        error_line("a.toml:12: material.density must be positive", "a.toml"),
        Some(12)
    );
    assert_eq!(
        error_line("a.toml:3: geometry: missing field `width`", "a.toml"),
        Some(3)
    );
    assert_eq!(error_line("a.toml: no line", "a.toml"), None);
    assert_eq!(error_line("b.toml:1: key", "a.toml"), None);
    assert_eq!(error_line("a.toml:1: ", "a.toml"), None);
}
