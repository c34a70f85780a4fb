//! Unit tests of the joint kernels: the elastic lanes against the scalar kernel, and the
//! softening curve's end values and integral.

use super::*;

/// The lane kernel gives the bits of `joint_forces` (zero damage history) wherever it
/// answers, and declines exactly when a point is past its elastic limit.
#[test]
fn elastic_lanes_match_the_scalar_kernel_bitwise() {
    let law = JointLaw {
        ft: 9.2e6,
        cohesion: 55.4e6,
        tan_phi: 35f64.to_radians().tan(),
        penalty: 5.5e11,
    };
    let z = softening_integral();
    // a small xorshift generator: the same cases on every run
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut uniform = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut answered, mut declined) = (0, 0);
    for _ in 0..4000 {
        let mut ranges = Vec::new();
        let mut xs = [[[0.0; 2]; 4]; LANES];
        let mut vs = [[[0.0; 2]; 4]; LANES];
        for l in 0..LANES {
            let len = 0.6e-3 + 0.8e-3 * uniform();
            let r = JointRanges::new(&law, len, 24.0, 300.0, z).expect("ranges");
            // openings and slips up to about 1.3 times the elastic limits
            let span = 1.3 * r.op;
            let angle = std::f64::consts::TAU * uniform();
            let (c, s) = (angle.cos(), angle.sin());
            let local = |p: [f64; 2]| [c * p[0] - s * p[1], s * p[0] + c * p[1]];
            let o0 = span * (2.0 * uniform() - 1.0);
            let o1 = span * (2.0 * uniform() - 1.0);
            let s0 = 0.2 * span * (2.0 * uniform() - 1.0);
            let s1 = 0.2 * span * (2.0 * uniform() - 1.0);
            // side A on the midline's left, the normal from A into B is -y locally
            xs[l] = [
                local([0.0, 0.0]),
                local([len, 0.0]),
                local([s0, -o0]),
                local([len + s1, -o1]),
            ];
            for node in vs[l].iter_mut() {
                *node = [2.0 * uniform() - 1.0, 2.0 * uniform() - 1.0];
            }
            ranges.push(r);
        }
        let refs = std::array::from_fn(|l| &ranges[l]);
        let scalar: Vec<JointResponse> = (0..LANES)
            .map(|l| joint_forces(&law, &ranges[l], &xs[l], &vs[l], [0.0; 3]))
            .collect();
        match joint_forces_elastic_x4(&law, refs, &xs, &vs) {
            Some((forces, power)) => {
                answered += 1;
                for l in 0..LANES {
                    assert!(scalar[l].damage.iter().all(|d| d.to_bits() == 0));
                    let bits = |f: &[[f64; 2]; 4]| f.map(|p| p.map(f64::to_bits));
                    assert_eq!(bits(&forces[l]), bits(&scalar[l].forces));
                    assert_eq!(power[l].to_bits(), scalar[l].power.to_bits());
                }
            }
            None => {
                declined += 1;
                assert!(scalar.iter().any(|r| r.damage.iter().any(|&d| d > 0.0)));
            }
        }
    }
    assert!(
        answered > 100 && declined > 100,
        "{answered} answered, {declined} declined"
    );
}

#[test]
fn softening_end_values_and_integral() {
    assert!((softening(0.0) - 1.0).abs() < 1e-12);
    assert!(softening(1.0).abs() < 1e-12);
    let i = softening_integral();
    assert!((i - 0.3863).abs() < 5e-4, "integral {i}");
}
