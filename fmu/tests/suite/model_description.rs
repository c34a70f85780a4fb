//! The committed model descriptions (`modelDescription/fmi2|fmi3/modelDescription.xml`)
//! against the value-reference table [`fdem_fmu::vars`]: read with `fmi-schema` (the
//! parser the `fmi` importer crate uses) and checked variable by variable, plus the
//! capability flags, the units, the model structure and a byte-for-byte comparison with
//! what `fdem-fmu-describe` generates.
//!
//! What fmi-schema 0.8 cannot read, and how it is checked here instead:
//! - FMI 2 `<Real>`/`<Integer>` children of `<ScalarVariable>`: fmi-schema keeps only
//!   `declaredType`, `start`, `derivative` and `reinit` and silently drops `unit`, `min`
//!   (and a `<String>`'s `start`). Those attributes are read with `xmlparser` (the
//!   tokenizer under fmi-schema), and every attribute found there must be one this test
//!   knows, so nothing the table does not declare slips in.
//! - FMI 3 `unit=` directly on `<Float64>` is rejected by fmi-schema (strict attributes);
//!   the model descriptions use `declaredType` -> `<TypeDefinitions>` -> `unit`, as the
//!   Reference-FMUs do, and the unit is followed through that chain.
//! - FMI 3 `<BaseUnit>` in fmi-schema spells the ampere and kelvin exponents `a` and `k`;
//!   our units use only kg, m and s, so that does not matter here.

use fdem_fmu::vars::{
    self, Causality, Initial, Start, Type, Var, Variability, TIME_VAR, VARIABLES,
};
use fmi_schema::fmi2 as s2;
use fmi_schema::fmi3 as s3;
use fmi_schema::fmi3::{AbstractVariableTrait, TypedVariableTrait};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::str::FromStr;

fn committed(version: &str) -> String {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("modelDescription")
        .join(version)
        .join("modelDescription.xml");
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

fn fmi2() -> s2::Fmi2ModelDescription {
    s2::Fmi2ModelDescription::from_str(&committed("fmi2"))
        .expect("fmi-schema must parse modelDescription/fmi2/modelDescription.xml")
}

fn fmi3() -> s3::Fmi3ModelDescription {
    fmi_schema::deserialize(&committed("fmi3"))
        .expect("fmi-schema must parse modelDescription/fmi3/modelDescription.xml")
}

/// The committed file must be exactly what the generator prints.
fn assert_generated(version: &str, generated: &str) {
    let file = committed(version);
    if file != generated {
        let line = file
            .lines()
            .zip(generated.lines())
            .position(|(a, b)| a != b)
            .unwrap_or_else(|| file.lines().count().min(generated.lines().count()));
        panic!(
            "modelDescription/{version}/modelDescription.xml differs from fdem_fmu::describe::{version}_xml() \
             (first difference at line {}: committed {:?}, generated {:?}); regenerate it with \
             `cargo build --release -p fdem-fmu && target/release/fdem-fmu-describe {version} > \
             modelDescription/{version}/modelDescription.xml` and commit it",
            line + 1,
            file.lines().nth(line).unwrap_or("<end of file>"),
            generated.lines().nth(line).unwrap_or("<end of file>"),
        );
    }
}

#[test]
fn fmi2_committed_file_is_the_generated_one() {
    assert_generated("fmi2", &fdem_fmu::describe::fmi2_xml());
}

#[test]
fn fmi3_committed_file_is_the_generated_one() {
    assert_generated("fmi3", &fdem_fmu::describe::fmi3_xml());
}

fn outputs() -> impl Iterator<Item = (usize, &'static Var)> {
    VARIABLES
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
}

fn start_real(v: &Var) -> Option<f64> {
    match v.start {
        Start::Real(x) => Some(x),
        _ => None,
    }
}

fn start_integer(v: &Var) -> Option<i32> {
    match v.start {
        Start::Integer(n) => Some(n),
        _ => None,
    }
}

fn start_bool(v: &Var) -> Option<bool> {
    match v.start {
        Start::Bool(b) => Some(b),
        _ => None,
    }
}

fn start_str(v: &Var) -> Option<&'static str> {
    match v.start {
        Start::Str(s) => Some(s),
        _ => None,
    }
}

// ------------------------------------------------------------------------------ FMI 2

/// `name -> (element tag, its attributes)` of the type element (`<Real>`, ...) inside each
/// `<ScalarVariable>`, read with xmlparser (entities are left as written; the table's
/// units and start values contain none).
fn fmi2_type_elements(xml: &str) -> BTreeMap<String, (String, BTreeMap<String, String>)> {
    use xmlparser::{ElementEnd, Token};
    let mut out = BTreeMap::new();
    let mut depth_tags: Vec<String> = Vec::new();
    let mut var_name: Option<String> = None;
    let mut current: Option<(String, BTreeMap<String, String>)> = None;
    for token in xmlparser::Tokenizer::from(xml) {
        match token.expect("modelDescription/fmi2 must be well-formed XML") {
            Token::ElementStart { local, .. } => {
                let tag = local.as_str().to_string();
                if depth_tags.last().is_some_and(|t| t == "ScalarVariable") {
                    current = Some((tag.clone(), BTreeMap::new()));
                }
                depth_tags.push(tag);
            }
            Token::Attribute { local, value, .. } => {
                let tag = depth_tags.last().map(String::as_str);
                if tag == Some("ScalarVariable") && local.as_str() == "name" {
                    var_name = Some(value.as_str().to_string());
                } else if let Some((t, attrs)) = current.as_mut() {
                    if Some(t.as_str()) == tag {
                        attrs.insert(local.as_str().to_string(), value.as_str().to_string());
                    }
                }
            }
            Token::ElementEnd { end, .. } => {
                let closes = match end {
                    ElementEnd::Open => false,
                    ElementEnd::Close(..) | ElementEnd::Empty => true,
                };
                if closes {
                    let tag = depth_tags.pop().unwrap_or_default();
                    if tag == "ScalarVariable" {
                        let name = var_name.take().expect("a ScalarVariable without a name");
                        let elem = current
                            .take()
                            .unwrap_or_else(|| panic!("ScalarVariable {name} has no type element"));
                        assert!(
                            out.insert(name.clone(), elem).is_none(),
                            "two ScalarVariables named {name}"
                        );
                    }
                }
            }
            _ => {}
        }
    }
    out
}

fn fmi2_causality(c: Causality) -> s2::Causality {
    match c {
        Causality::Parameter => s2::Causality::Parameter,
        Causality::Input => s2::Causality::Input,
        Causality::Output => s2::Causality::Output,
        Causality::Independent => s2::Causality::Independent,
    }
}

fn fmi2_variability(v: Variability) -> s2::Variability {
    match v {
        Variability::Fixed => s2::Variability::Fixed,
        Variability::Discrete => s2::Variability::Discrete,
        Variability::Continuous => s2::Variability::Continuous,
    }
}

fn fmi2_initial(i: Option<Initial>) -> Option<s2::Initial> {
    i.map(|i| match i {
        Initial::Exact => s2::Initial::Exact,
        Initial::Calculated => s2::Initial::Calculated,
    })
}

#[test]
fn fmi2_variables_match_the_table() {
    let md = fmi2();
    let raw = fmi2_type_elements(&committed("fmi2"));
    let vars = &md.model_variables.variables;
    assert_eq!(
        vars.len(),
        VARIABLES.len(),
        "FMI 2 declares {} variables, the table has {} (time is FMI 3 only)",
        vars.len(),
        VARIABLES.len()
    );
    for (i, (sv, v)) in vars.iter().zip(VARIABLES.iter()).enumerate() {
        let at = format!("FMI 2 variable {} (index {})", v.name, i + 1);
        assert_eq!(
            sv.name, v.name,
            "{at}: name (the order must be the table's)"
        );
        assert_eq!(sv.value_reference, v.vr, "{at}: valueReference");
        assert_eq!(sv.causality, fmi2_causality(v.causality), "{at}: causality");
        assert_eq!(
            sv.variability,
            Some(fmi2_variability(v.variability)),
            "{at}: variability"
        );
        assert_eq!(sv.initial, fmi2_initial(v.initial), "{at}: initial");
        assert_eq!(
            sv.description.as_deref(),
            Some(v.description),
            "{at}: description"
        );

        let (tag, attrs) = raw
            .get(v.name)
            .unwrap_or_else(|| panic!("{at}: no type element found by xmlparser"));
        let want_tag = match v.ty {
            Type::Real => "Real",
            Type::Integer => "Integer",
            Type::Boolean => "Boolean",
            Type::String => "String",
        };
        assert_eq!(tag, want_tag, "{at}: type element");
        match (&sv.elem, v.ty) {
            (s2::ScalarVariableElement::Real(r), Type::Real) => {
                assert_eq!(
                    r.start.map(f64::to_bits),
                    start_real(v).map(f64::to_bits),
                    "{at}: start"
                );
                assert_eq!(r.declared_type, None, "{at}: declaredType");
            }
            (s2::ScalarVariableElement::Integer(n), Type::Integer) => {
                assert_eq!(n.start, start_integer(v), "{at}: start");
            }
            (s2::ScalarVariableElement::Boolean(b), Type::Boolean) => {
                assert_eq!(b.start, start_bool(v), "{at}: start");
            }
            (s2::ScalarVariableElement::String, Type::String) => {
                assert_eq!(
                    attrs.get("start").map(String::as_str),
                    start_str(v),
                    "{at}: start"
                );
            }
            (e, t) => panic!("{at}: fmi-schema reads {e:?}, the table says {t:?}"),
        }
        // the attributes fmi-schema drops
        assert_eq!(
            attrs.get("unit").map(String::as_str),
            v.unit.map(|u| u.name),
            "{at}: unit"
        );
        assert_eq!(
            attrs
                .get("min")
                .map(|m| m.parse::<f64>().expect("min must be a number")),
            v.min,
            "{at}: min"
        );
        if let Some(s) = attrs.get("start") {
            match v.start {
                Start::Real(x) => assert_eq!(s.parse::<f64>().ok(), Some(x), "{at}: start text"),
                Start::Integer(n) => assert_eq!(s.parse::<i32>().ok(), Some(n), "{at}: start text"),
                Start::Bool(b) => assert_eq!(s.parse::<bool>().ok(), Some(b), "{at}: start text"),
                Start::Str(t) => assert_eq!(s, t, "{at}: start text"),
                Start::None => panic!("{at}: start = {s:?}, the table has none"),
            }
        }
        for k in attrs.keys() {
            assert!(
                ["unit", "min", "start"].contains(&k.as_str()),
                "{at}: unexpected attribute {k} on <{tag}>"
            );
        }
    }
}

#[test]
fn fmi2_units_capabilities_and_structure() {
    let md = fmi2();
    assert_eq!(md.fmi_version, "2.0");
    assert_eq!(md.model_name, fdem_fmu::MODEL_IDENTIFIER);
    assert_eq!(md.guid, fdem_fmu::GUID, "guid must be fdem_fmu::GUID");
    assert_eq!(md.version.as_deref(), Some(fdem_fmu::VERSION));
    assert!(md.model_exchange.is_none(), "co-simulation only");
    let cs = md.co_simulation.as_ref().expect("a <CoSimulation> element");
    assert_eq!(cs.model_identifier, fdem_fmu::MODEL_IDENTIFIER);
    assert_eq!(cs.can_handle_variable_communication_step_size, Some(true));
    assert_eq!(cs.can_get_and_set_fmu_state, Some(true));
    assert_eq!(cs.can_serialize_fmu_state, Some(true));
    assert_eq!(cs.can_not_use_memory_management_functions, Some(true));
    assert_eq!(cs.can_be_instantiated_only_once_per_process, Some(false));
    assert_eq!(cs.can_interpolate_inputs, Some(false));
    assert_eq!(cs.can_run_asynchronuously, Some(false));
    assert_eq!(cs.max_output_derivative_order, Some(0));
    assert_eq!(cs.provides_directional_derivative, Some(false));

    let de = md
        .default_experiment
        .as_ref()
        .expect("a <DefaultExperiment>");
    assert_eq!(de.start_time, Some(0.0));
    assert_eq!(de.stop_time, Some(fdem_fmu::describe::DEFAULT_STOP_TIME));
    assert_eq!(de.step_size, Some(fdem_fmu::describe::DEFAULT_STEP_SIZE));

    let cats: Vec<&str> = md
        .log_categories
        .as_ref()
        .expect("<LogCategories>")
        .categories
        .iter()
        .map(|c| c.name.as_str())
        .collect();
    assert_eq!(cats, fdem_fmu::log::CATEGORIES.map(|c| c.0));

    let units = &md
        .unit_definitions
        .as_ref()
        .expect("<UnitDefinitions>")
        .units;
    assert_eq!(units.len(), vars::UNITS.len(), "one <Unit> per table unit");
    for (u, want) in units.iter().zip(vars::UNITS.iter()) {
        assert_eq!(u.name, want.name);
        let nz = |e: i32| (e != 0).then_some(e);
        match &u.base_unit {
            Some(b) => {
                assert_eq!(
                    (b.kg, b.m, b.s),
                    (nz(want.kg), nz(want.m), nz(want.s)),
                    "unit {}: base unit exponents (kg, m, s)",
                    want.name
                );
                assert_eq!(
                    (b.a, b.k, b.mol, b.cd, b.rad),
                    (None, None, None, None, None)
                );
                assert_eq!((b.factor, b.offset), (None, None));
            }
            None => assert_eq!((want.kg, want.m, want.s), (0, 0, 0), "unit {}", want.name),
        }
    }
    // every variable's unit is declared
    let raw = fmi2_type_elements(&committed("fmi2"));
    for (name, (_, attrs)) in &raw {
        if let Some(u) = attrs.get("unit") {
            assert!(
                units.iter().any(|d| &d.name == u),
                "{name}: unit {u} is not declared"
            );
        }
    }

    let want: Vec<u32> = outputs().map(|(i, _)| i as u32 + 1).collect();
    assert!(!want.is_empty());
    let ms = &md.model_structure;
    let got: Vec<u32> = ms.outputs.unknowns.iter().map(|u| u.index).collect();
    assert_eq!(
        got, want,
        "ModelStructure/Outputs: the 1-based indices of the outputs"
    );
    let got: Vec<u32> = ms
        .initial_unknowns
        .unknowns
        .iter()
        .map(|u| u.index)
        .collect();
    assert_eq!(
        got, want,
        "ModelStructure/InitialUnknowns: the outputs (initial = calculated)"
    );
    assert!(
        ms.derivatives.unknowns.is_empty(),
        "no derivatives in co-simulation"
    );
}

// ------------------------------------------------------------------------------ FMI 3

fn fmi3_causality(c: Causality) -> s3::Causality {
    match c {
        Causality::Parameter => s3::Causality::Parameter,
        Causality::Input => s3::Causality::Input,
        Causality::Output => s3::Causality::Output,
        Causality::Independent => s3::Causality::Independent,
    }
}

fn fmi3_variability(v: Variability) -> s3::Variability {
    match v {
        Variability::Fixed => s3::Variability::Fixed,
        Variability::Discrete => s3::Variability::Discrete,
        Variability::Continuous => s3::Variability::Continuous,
    }
}

fn fmi3_initial(i: Option<Initial>) -> Option<s3::Initial> {
    i.map(|i| match i {
        Initial::Exact => s3::Initial::Exact,
        Initial::Calculated => s3::Initial::Calculated,
    })
}

/// The unit of an FMI 3 variable: its declaredType's `<Float64Type unit=...>`.
fn fmi3_unit<'a>(
    md: &'a s3::Fmi3ModelDescription,
    declared: Option<&str>,
    at: &str,
) -> Option<&'a str> {
    let name = declared?;
    let defs = &md
        .type_definitions
        .as_ref()
        .expect("<TypeDefinitions>")
        .type_definitions;
    let t = defs
        .iter()
        .find_map(|t| match t {
            s3::TypeDefinition::Float64(f) if f.name == name => Some(f),
            _ => None,
        })
        .unwrap_or_else(|| panic!("{at}: declaredType {name} is not a <Float64Type>"));
    Some(
        t.unit
            .as_deref()
            .unwrap_or_else(|| panic!("{at}: <Float64Type name={name}> has no unit")),
    )
}

/// The type element of one FMI 3 variable (`<Float64>`, `<Int32>`, `<Boolean>`,
/// `<String>`) against the table: variability, initial, start, min, max, unit.
fn fmi3_typed_variable_matches(
    md: &s3::Fmi3ModelDescription,
    mv: &s3::Variable,
    v: &Var,
    at: &str,
) {
    match (mv, v.ty) {
        (s3::Variable::Float64(f), Type::Real) => {
            assert_eq!(
                f.variability,
                Some(fmi3_variability(v.variability)),
                "{at}: variability"
            );
            assert_eq!(f.initial, fmi3_initial(v.initial), "{at}: initial");
            assert_eq!(
                f.start
                    .as_ref()
                    .map(|s| s.0.iter().map(|x| x.to_bits()).collect::<Vec<_>>()),
                start_real(v).map(|x| vec![x.to_bits()]),
                "{at}: start"
            );
            assert_eq!(f.min, v.min, "{at}: min");
            assert_eq!(f.max, None, "{at}: max");
            assert_eq!(
                fmi3_unit(md, f.declared_type(), at),
                v.unit.map(|u| u.name),
                "{at}: unit (through declaredType)"
            );
            assert_eq!(
                f.declared_type(),
                v.unit.map(|u| u.quantity),
                "{at}: declaredType"
            );
        }
        (s3::Variable::Int32(n), Type::Integer) => {
            assert_eq!(
                n.variability,
                Some(fmi3_variability(v.variability)),
                "{at}: variability"
            );
            assert_eq!(n.initial, fmi3_initial(v.initial), "{at}: initial");
            assert_eq!(
                n.start.as_ref().map(|s| s.0.clone()),
                start_integer(v).map(|x| vec![x]),
                "{at}: start"
            );
            assert_eq!(n.min.map(f64::from), v.min, "{at}: min");
            assert_eq!(n.declared_type(), None, "{at}: declaredType");
            assert!(v.unit.is_none(), "{at}: the table gives an Int32 a unit");
        }
        (s3::Variable::Boolean(b), Type::Boolean) => {
            assert_eq!(
                b.variability,
                Some(fmi3_variability(v.variability)),
                "{at}: variability"
            );
            assert_eq!(b.initial, fmi3_initial(v.initial), "{at}: initial");
            assert_eq!(
                b.start.as_deref().and_then(|s| s.first().copied()),
                start_bool(v),
                "{at}: start"
            );
            assert!(v.min.is_none() && v.unit.is_none(), "{at}");
        }
        (s3::Variable::String(s), Type::String) => {
            assert_eq!(
                s.variability,
                Some(fmi3_variability(v.variability)),
                "{at}: variability"
            );
            assert_eq!(s.initial, fmi3_initial(v.initial), "{at}: initial");
            let starts: Vec<&str> = s.start.iter().map(|s| s.value.as_str()).collect();
            assert_eq!(
                starts,
                start_str(v).into_iter().collect::<Vec<_>>(),
                "{at}: start"
            );
        }
        (e, t) => panic!("{at}: fmi-schema reads {e:?}, the table says {t:?}"),
    }
}

#[test]
fn fmi3_variables_match_the_table() {
    let md = fmi3();
    let vars = &md.model_variables.variables;
    let table: Vec<&Var> = std::iter::once(&TIME_VAR).chain(VARIABLES.iter()).collect();
    assert_eq!(
        vars.len(),
        table.len(),
        "FMI 3 declares {} variables, the table has {} with time",
        vars.len(),
        table.len()
    );
    for (mv, v) in vars.iter().zip(table) {
        let at = format!("FMI 3 variable {}", v.name);
        let a: &dyn AbstractVariableTrait = match mv {
            s3::Variable::Float64(x) => x,
            s3::Variable::Int32(x) => x,
            s3::Variable::Boolean(x) => x,
            s3::Variable::String(x) => x,
            other => panic!("{at}: unexpected element {other:?}"),
        };
        assert_eq!(
            a.name(),
            v.name,
            "{at}: name (the order must be the table's)"
        );
        assert_eq!(a.value_reference(), v.vr, "{at}: valueReference");
        assert_eq!(
            a.causality(),
            fmi3_causality(v.causality),
            "{at}: causality"
        );
        assert_eq!(a.description(), Some(v.description), "{at}: description");
        fmi3_typed_variable_matches(&md, mv, v, &at);
    }
    let independent: Vec<&str> = md
        .model_variables
        .iter_abstract()
        .filter(|v| v.causality() == s3::Causality::Independent)
        .map(|v| v.name())
        .collect();
    assert_eq!(
        independent,
        ["time"],
        "exactly one independent variable, time"
    );
}

#[test]
fn fmi3_units_capabilities_and_structure() {
    let md = fmi3();
    assert_eq!(md.fmi_version, "3.0");
    assert_eq!(md.model_name, fdem_fmu::MODEL_IDENTIFIER);
    assert_eq!(
        md.instantiation_token,
        fdem_fmu::GUID,
        "instantiationToken must be fdem_fmu::GUID"
    );
    assert_eq!(md.version.as_deref(), Some(fdem_fmu::VERSION));
    assert!(
        md.model_exchange.is_none() && md.scheduled_execution.is_none(),
        "co-simulation only"
    );
    let cs = md.co_simulation.as_ref().expect("a <CoSimulation> element");
    assert_eq!(cs.model_identifier, fdem_fmu::MODEL_IDENTIFIER);
    assert_eq!(cs.can_handle_variable_communication_step_size, Some(true));
    assert_eq!(cs.can_get_and_set_fmu_state, Some(true));
    assert_eq!(cs.can_serialize_fmu_state, Some(true));
    assert_eq!(cs.can_be_instantiated_only_once_per_process, Some(false));
    assert_eq!(cs.has_event_mode, Some(false));
    assert_eq!(cs.provides_intermediate_update, Some(false));
    assert_eq!(cs.can_return_early_after_intermediate_update, Some(false));
    assert_eq!(cs.provides_directional_derivatives, Some(false));
    assert_eq!(cs.provides_adjoint_derivatives, Some(false));
    assert_eq!(cs.max_output_derivative_order, Some(0));

    let de = md
        .default_experiment
        .as_ref()
        .expect("a <DefaultExperiment>");
    assert_eq!(de.start_time, Some(0.0));
    assert_eq!(de.stop_time, Some(fdem_fmu::describe::DEFAULT_STOP_TIME));
    assert_eq!(de.step_size, Some(fdem_fmu::describe::DEFAULT_STEP_SIZE));

    let cats: Vec<&str> = md
        .log_categories
        .as_ref()
        .expect("<LogCategories>")
        .categories
        .iter()
        .map(|c| c.name.as_str())
        .collect();
    assert_eq!(cats, fdem_fmu::log::CATEGORIES.map(|c| c.0));

    fmi3_units_and_type_definitions(&md);
    fmi3_model_structure(&md);
}

/// One `<Unit>` per table unit with its base-unit exponents, and one `<Float64Type>` per
/// unit, named after its quantity.
fn fmi3_units_and_type_definitions(md: &s3::Fmi3ModelDescription) {
    let units = &md
        .unit_definitions
        .as_ref()
        .expect("<UnitDefinitions>")
        .units;
    assert_eq!(units.len(), vars::UNITS.len(), "one <Unit> per table unit");
    for (u, want) in units.iter().zip(vars::UNITS.iter()) {
        assert_eq!(u.name, want.name);
        let nz = |e: i32| (e != 0).then_some(e);
        match &u.base_unit {
            Some(b) => assert_eq!(
                (b.kg, b.m, b.s),
                (nz(want.kg), nz(want.m), nz(want.s)),
                "unit {}: base unit exponents (kg, m, s)",
                want.name
            ),
            None => assert_eq!((want.kg, want.m, want.s), (0, 0, 0), "unit {}", want.name),
        }
    }
    // one Float64Type per unit, named after its quantity, whose unit is declared
    let defs = &md
        .type_definitions
        .as_ref()
        .expect("<TypeDefinitions>")
        .type_definitions;
    assert_eq!(defs.len(), vars::UNITS.len());
    for (t, want) in defs.iter().zip(vars::UNITS.iter()) {
        let s3::TypeDefinition::Float64(f) = t else {
            panic!("type definition {t:?} is not a Float64Type");
        };
        assert_eq!(f.name, want.quantity);
        assert_eq!(f.quantity.as_deref(), Some(want.quantity));
        assert_eq!(f.unit.as_deref(), Some(want.name));
        assert!(units.iter().any(|u| u.name == want.name));
    }
}

/// `<ModelStructure>`: the outputs, as outputs and as initial unknowns, and nothing else.
fn fmi3_model_structure(md: &s3::Fmi3ModelDescription) {
    let want: Vec<u32> = outputs().map(|(_, v)| v.vr).collect();
    let pick = |initial: bool| -> Vec<u32> {
        md.model_structure
            .unknowns
            .iter()
            .filter_map(|u| match (u, initial) {
                (s3::VariableDependency::Output(x), false) => Some(x.value_reference),
                (s3::VariableDependency::InitialUnknown(x), true) => Some(x.value_reference),
                _ => None,
            })
            .collect()
    };
    assert_eq!(
        pick(false),
        want,
        "ModelStructure/Output: the outputs' value references"
    );
    assert_eq!(
        pick(true),
        want,
        "ModelStructure/InitialUnknown: the outputs"
    );
    assert_eq!(
        md.model_structure.unknowns.len(),
        2 * want.len(),
        "no other ModelStructure entries (no states, event indicators, clocks)"
    );
}
