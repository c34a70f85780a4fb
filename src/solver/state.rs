//! The saved state: everything that evolves in time. `Clone` and serde; scratch buffers
//! live in `step::Workspace` and are rebuilt from this.

use crate::setup::model::Model;
use crate::solver::records::{BreakEvent, BrokenCounts, CrackLengths};
use serde::{Deserialize, Serialize};

/// A prescribed velocity on one node (tests, custom boundary conditions).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NodeConstraint {
    pub node: u32,
    /// prescribed x velocity [m s-1], if any
    pub vx: Option<f64>,
    /// prescribed y velocity [m s-1], if any
    pub vy: Option<f64>,
}

/// Joint status values in [`State::joint_status`].
pub const INTACT: u8 = 0;
pub const BROKEN: u8 = 1;
/// broken during the current step, not yet processed by the fracture stage
pub const JUST_BROKEN: u8 = 2;

/// Everything that evolves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// simulated time [s]
    pub time: f64,
    pub steps: u64,
    /// top platen velocity, positive closes [m s-1]
    pub platen_velocity: f64,
    /// platen friction coefficient [1]
    pub platen_friction: f64,
    /// top platen travel (downwards) [m]
    pub platen_travel: f64,
    /// platens act (false in tests that load through node constraints)
    pub platens_enabled: bool,
    /// node positions and velocities [m], [m s-1]
    pub x: Vec<[f64; 2]>,
    pub v: Vec<[f64; 2]>,
    /// largest damage reached at end 0, midpoint, end 1 of each joint [1]
    pub joint_damage: Vec<[f64; 3]>,
    /// damage type of each joint, 0 shear .. 1 tension (at breakage for broken joints) [1]
    pub joint_type: Vec<f64>,
    pub joint_status: Vec<u8>,
    /// time of breakage, -1 while intact [s]
    pub joint_break_time: Vec<f64>,
    /// work absorbed by each joint so far [J m-1]
    pub joint_work: Vec<f64>,
    pub events: Vec<BreakEvent>,
    pub broken: BrokenCounts,
    pub crack_length: CrackLengths,
    /// free-edge bits per triangle
    pub tri_free: Vec<u8>,
    /// contact candidate pairs (i < j), sorted
    pub contact_pairs: Vec<[u32; 2]>,
    /// stored tangential forces per pair: edges of i against j, then edges of j against i [N m-1]
    pub contact_tangential: Vec<[f64; 6]>,
    /// bound on node travel since the last broad-phase build [m]
    pub contact_travel: f64,
    pub contact_rebuild: bool,
    /// stored tangential platen forces per platen node (top, bottom) [N m-1]
    pub platen_tangential: Vec<[f64; 2]>,
    /// normal forces on the top and bottom platen in the last step [N m-1]
    pub top_force: f64,
    pub bottom_force: f64,
    /// energy accumulators [J m-1]
    pub external_work: f64,
    pub damping_energy: f64,
    pub friction_energy: f64,
    pub contact_work: f64,
    /// work absorbed by all joints, with time-centred velocities [J m-1]
    pub joint_work_total: f64,
    /// energy released by joint damage: per joint and step where its damage grew, its
    /// stored energy at the step's separations before less after, and all of it when it
    /// broke [J m-1]
    #[serde(default)]
    pub damage_released: f64,
    pub constraints: Vec<NodeConstraint>,
    /// the confining pressure on the free outer boundary [Pa]; not in the bincode form
    /// of the state (a state of 0 keeps the bytes of the states before it): `Solver::
    /// save_state` appends it as a trailer when it is not 0
    #[serde(skip)]
    pub confining_pressure: f64,
}

impl State {
    /// The state at rest in the reference configuration.
    pub fn initial(model: &Model) -> State {
        let nj = model.n_joints();
        let nn = model.n_nodes();
        let l = &model.case.loading;
        State {
            time: 0.0,
            steps: 0,
            platen_velocity: l.platen_velocity,
            platen_friction: l.platen_friction,
            platen_travel: 0.0,
            platens_enabled: true,
            x: model.x0.clone(),
            v: vec![[0.0; 2]; nn],
            joint_damage: vec![[0.0; 3]; nj],
            joint_type: vec![0.5; nj],
            joint_status: vec![INTACT; nj],
            joint_break_time: vec![-1.0; nj],
            joint_work: vec![0.0; nj],
            events: Vec::new(),
            broken: BrokenCounts::default(),
            crack_length: CrackLengths::default(),
            tri_free: model.tri_free0.clone(),
            contact_pairs: Vec::new(),
            contact_tangential: Vec::new(),
            contact_travel: 0.0,
            contact_rebuild: true,
            platen_tangential: vec![[0.0; 2]; model.platen_nodes.len()],
            top_force: 0.0,
            bottom_force: 0.0,
            external_work: 0.0,
            damping_energy: 0.0,
            friction_energy: 0.0,
            contact_work: 0.0,
            joint_work_total: 0.0,
            damage_released: 0.0,
            constraints: Vec::new(),
            confining_pressure: 0.0,
        }
    }

    /// Check that the array sizes fit `model`.
    pub fn fits(&self, model: &Model) -> Result<(), String> {
        let (nn, nj, nt) = (model.n_nodes(), model.n_joints(), model.n_triangles());
        let checks = [
            ("x", self.x.len(), nn),
            ("v", self.v.len(), nn),
            ("joint_damage", self.joint_damage.len(), nj),
            ("joint_type", self.joint_type.len(), nj),
            ("joint_status", self.joint_status.len(), nj),
            ("joint_break_time", self.joint_break_time.len(), nj),
            ("joint_work", self.joint_work.len(), nj),
            ("tri_free", self.tri_free.len(), nt),
            (
                "contact_tangential",
                self.contact_tangential.len(),
                self.contact_pairs.len(),
            ),
            (
                "platen_tangential",
                self.platen_tangential.len(),
                model.platen_nodes.len(),
            ),
        ];
        for (name, got, want) in checks {
            if got != want {
                return Err(format!("{name} has {got} entries, the model needs {want}"));
            }
        }
        if self
            .contact_pairs
            .iter()
            .any(|p| p[0] as usize >= nt || p[1] as usize >= nt)
        {
            return Err("a contact pair names a triangle outside the mesh".into());
        }
        if self.constraints.iter().any(|c| c.node as usize >= nn) {
            return Err("a constraint names a node outside the mesh".into());
        }
        Ok(())
    }
}
