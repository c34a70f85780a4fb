//! Shared helpers of the integration tests.

use fdem::setup::case::Case;

/// Granite of the seed's Table 1 with our first fracture energies and penalties, and a
/// rectangle of `w x h` [m] at element size `el` [m].
pub fn granite_case(w: f64, h: f64, el: f64) -> Case {
    let text = format!(
        r#"
title = "test"
[material]
youngs_modulus = 55e9
poissons_ratio = 0.15
density = 2650.0
tensile_strength = 9.2e6
cohesion = 55.4e6
friction_angle_deg = 35.0
fracture_energy_i = 30.0
fracture_energy_ii = 300.0
joint_penalty = 5.5e11
contact_penalty = 5.5e11
damping_ratio = 0.0
rock_friction = 0.6
[geometry]
shape = "rectangle"
width = {w}
height = {h}
[mesh]
element_size = {el}
[loading]
platen_velocity = 0.1
platen_friction = 0.5
[loading.stop]
end_axial_strain = 0.01
"#
    );
    toml::from_str(&text).expect("test case parses")
}
