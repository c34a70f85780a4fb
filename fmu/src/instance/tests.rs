//! The state machine and the values without a solver: which phases each call is allowed
//! in, refused values changing nothing, Reset back to the start values, the FMU state's
//! header. (The paths through a built model are tested by `tests/suite/importer.rs` and
//! the fmpy tests.)

use super::*;
use crate::log::{Callback, Logger};
use crate::status::Status;
use crate::vars::vr;

fn instance() -> Instance {
    Instance::new(
        Logger::new(Callback::None, std::ptr::null_mut(), "t", false),
        None,
    )
}

#[test]
fn each_call_is_allowed_in_the_phases_of_its_mask() {
    use Phase::*;
    let phases = [
        Instantiated,
        Initialization,
        Step,
        StepFailed,
        Terminated,
        Error,
    ];
    let allowed = |m: u32| -> Vec<Phase> { phases.into_iter().filter(|p| p.is_in(m)).collect() };
    assert_eq!(allowed(mask::ALL), phases);
    assert_eq!(allowed(mask::ENTER_INIT), [Instantiated]);
    assert_eq!(allowed(mask::EXIT_INIT), [Initialization]);
    assert_eq!(allowed(mask::DO_STEP), [Step]);
    assert_eq!(allowed(mask::TERMINATE), [Step, StepFailed]);
    assert_eq!(allowed(mask::SET_PARAMETER), [Instantiated, Initialization]);
    assert_eq!(
        allowed(mask::SET_INPUT),
        [Instantiated, Initialization, Step]
    );
    assert_eq!(
        allowed(mask::GET),
        [Initialization, Step, StepFailed, Terminated, Error]
    );
    assert_eq!(allowed(mask::SET_STATE), allowed(mask::GET_STATE));
}

#[test]
fn a_refused_value_changes_nothing() {
    let mut i = instance();
    let e = i
        .set_real(
            "fmi2SetReal",
            &[vr::PLATEN_VELOCITY, vr::ELEMENT_SIZE],
            &[0.2, -1.0],
        )
        .unwrap_err();
    assert_eq!(e.status, Status::Error);
    assert!(
        e.message.contains("element_size = -1 refused"),
        "{}",
        e.message
    );
    assert_eq!(i.platen_velocity, vars::START_PLATEN_VELOCITY);
    assert_eq!(i.params, Params::default());
    let e = i
        .set_real("fmi3SetFloat64", &[vr::AXIAL_FORCE], &[1.0])
        .unwrap_err();
    assert!(e.message.contains("is an output"), "{}", e.message);
    let e = i
        .set_integer("fmi2SetInteger", &[vr::AXIAL_FORCE], &[1])
        .unwrap_err();
    assert!(e.message.contains("not Integer"), "{}", e.message);
}

#[test]
fn reset_gives_the_start_values_back() {
    let mut i = instance();
    i.set_real("fmi2SetReal", &[vr::ELEMENT_SIZE], &[4e-3])
        .expect("a parameter before initialization");
    i.setup_experiment(0.5, Some(1.0))
        .expect("a start and a stop");
    i.enter_initialization().expect("no model is built yet");
    assert_eq!(i.phase(), Phase::Initialization);
    assert_eq!(i.time(), 0.5);
    assert!(i.check("fmi2DoStep", mask::DO_STEP).is_err());
    assert!(
        i.get_state().is_err(),
        "no FMU state before the model exists"
    );
    i.reset().expect("nothing to close");
    assert_eq!(i.phase(), Phase::Instantiated);
    assert_eq!(i.params, Params::default());
    assert_eq!((i.start_time, i.stop_time), (0.0, None));
}

#[test]
fn the_experiment_is_checked() {
    let mut i = instance();
    assert!(i.setup_experiment(f64::NAN, None).is_err());
    let e = i.setup_experiment(1.0, Some(0.5)).unwrap_err();
    assert!(e.message.contains("stopTime"), "{}", e.message);
}

#[test]
fn a_state_without_the_header_is_refused() {
    let e = FmuState::deserialize(b"not a state").unwrap_err();
    assert!(e.message.contains("no FDEMFMU1 header"), "{}", e.message);
    let mut bytes = b"FDEMFMU1".to_vec();
    bytes.extend_from_slice(&[0; 8]);
    bytes.extend_from_slice(b"garbage");
    let e = FmuState::deserialize(&bytes).unwrap_err();
    assert!(e.message.contains("corrupt"), "{}", e.message);
}
