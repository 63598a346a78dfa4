//! Contact environments and a wrist force/torque sensor (sections B.9-B.14 of the chapter 4-5
//! digest).
//!
//! * [`Plane`]: a unilateral spring-damper half-space (a wall, a plate) with regularised Coulomb
//!   friction: `F_n = max(0, k_e delta + D_e deltadot)` for a penetration `delta > 0`, tangential
//!   friction `-mu F_n v_t / max(|v_t|, v_eps)`; a bilateral option for the linear analyses.
//! * [`MassContact1d`]: the 1-dof mass-spring(-damper) plant of sections B.10 and B.14
//!   (`m xdd = f - D xdot - f_e - f_per`), with a gap before contact, impacts, contact events and
//!   RK4 integration.
//! * [`WrenchSensor`]: a simulated wrist force/torque sensor: the frame change from the sensor
//!   to the control frame, gravity compensation of the tool, first-order filtering and seeded
//!   Gaussian noise.
//! * [`ContactSimulation`]: an arm [`Plant`] touching planes at its tool point, the physics step
//!   separate from the controller period (the torque is held, zero-order hold) and checked
//!   against the contact stiffness (`dt << 2 / omega_n`).
//!
//! Sign convention (the digest's pitfall): a "force on the tool" is what the environment
//! exerts on the robot; the wrench the controllers use, F of [5.34], is the opposite, what the
//! robot exerts on the environment.

use kinesight_robot::{Frame, KinematicsData, Robot};
use kinesight_spatial::{Pose, Wrench, wrench_transform};
use nalgebra::{Translation3, Unit, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::plant::{JointState, Plant, PlantError};

/// Everything that can go wrong building or stepping a contact simulation.
#[derive(Debug, thiserror::Error)]
pub enum ContactError {
    /// A parameter out of its valid range.
    #[error("contact: parameter `{name}` = {value}: {problem}")]
    Parameter {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The valid range.
        problem: &'static str,
    },
    /// The physics step is too long for the contact stiffness.
    #[error(
        "physics step {dt} s is too long for contact stiffness {stiffness} N/m on an effective \
         mass of {mass} kg: it must be below {bound} s (0.1 x 2/omega_n)"
    )]
    StiffStep {
        /// The plant step (s).
        dt: f64,
        /// The stiffness (N/m).
        stiffness: f64,
        /// The effective mass along the normal (kg).
        mass: f64,
        /// The largest step accepted (s).
        bound: f64,
    },
    /// The plant failed.
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// A model evaluation failed.
    #[error(transparent)]
    Robot(#[from] kinesight_robot::RobotError),
}

fn positive(name: &'static str, value: f64, allow_zero: bool) -> Result<(), ContactError> {
    if value.is_finite() && (value > 0.0 || (allow_zero && value == 0.0)) {
        Ok(())
    } else {
        Err(ContactError::Parameter { name, value, problem: "must be finite and positive" })
    }
}

/// The largest physics step accepted for a contact of stiffness `k_e` on mass `m`:
/// `0.1 x 2 / omega_n`, `omega_n = sqrt(k_e / m)` (explicit integrators go unstable near
/// `2 / omega_n`; a tenth of it keeps the contact oscillation resolved).
pub fn max_step(stiffness: f64, mass: f64) -> f64 {
    0.1 * 2.0 / (stiffness / mass).sqrt()
}

/// The contact force of one plane at one point.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactForce {
    /// Force the environment exerts on the tool (world frame, N).
    pub force: Vector3<f64>,
    /// The normal force magnitude F_n (N).
    pub normal_force: f64,
    /// Penetration delta (m), > 0 inside the plane.
    pub penetration: f64,
    /// Whether the point touches (F_n > 0, or delta > 0 for a bilateral plane).
    pub in_contact: bool,
}

/// A spring-damper half-space with Coulomb friction: free space lies on the side of `normal`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// A point of the surface (world frame).
    pub point: Vector3<f64>,
    /// The outward unit normal (towards free space).
    pub normal: Unit<Vector3<f64>>,
    /// k_e (N/m).
    pub stiffness: f64,
    /// D_e (N s/m), acting only in contact.
    pub damping: f64,
    /// Coulomb coefficient mu.
    pub friction: f64,
    /// Regularisation velocity v_eps of the Coulomb law (m/s): viscous below it.
    pub slip_velocity: f64,
    /// A bilateral spring (pulls as well as pushes, no gap): for the linear analyses only.
    pub bilateral: bool,
}

impl Plane {
    /// A frictionless unilateral plane.
    pub fn new(
        point: Vector3<f64>,
        normal: Vector3<f64>,
        stiffness: f64,
        damping: f64,
    ) -> Result<Self, ContactError> {
        positive("stiffness", stiffness, false)?;
        positive("damping", damping, true)?;
        let norm = normal.norm();
        if !(norm.is_finite() && norm > 0.0 && point.iter().all(|v| v.is_finite())) {
            return Err(ContactError::Parameter {
                name: "normal",
                value: norm,
                problem: "the normal must be a finite non-zero vector and the point finite",
            });
        }
        Ok(Self {
            point,
            normal: Unit::new_normalize(normal),
            stiffness,
            damping,
            friction: 0.0,
            slip_velocity: 1e-3,
            bilateral: false,
        })
    }

    /// The same plane with Coulomb friction `mu` regularised below `slip_velocity`.
    pub fn with_friction(mut self, mu: f64, slip_velocity: f64) -> Result<Self, ContactError> {
        positive("friction", mu, true)?;
        positive("slip_velocity", slip_velocity, false)?;
        self.friction = mu;
        self.slip_velocity = slip_velocity;
        Ok(self)
    }

    /// The same plane as a bilateral spring.
    pub fn bilateral(mut self) -> Self {
        self.bilateral = true;
        self
    }

    /// Penetration `delta = (point - p) . n` (> 0 inside).
    pub fn penetration(&self, p: &Vector3<f64>) -> f64 {
        (self.point - p).dot(&self.normal)
    }

    /// The force on a point at `p` moving at `v` (world frame).
    pub fn force(&self, p: &Vector3<f64>, v: &Vector3<f64>) -> ContactForce {
        let n = self.normal.into_inner();
        let delta = self.penetration(p);
        if delta <= 0.0 && !self.bilateral {
            return ContactForce { penetration: delta, ..ContactForce::default() };
        }
        let delta_dot = -v.dot(&n);
        let mut fn_ = self.stiffness * delta + self.damping * delta_dot;
        if !self.bilateral {
            fn_ = fn_.max(0.0);
        }
        let vt = v - n * v.dot(&n);
        let speed = vt.norm();
        let friction = if self.friction > 0.0 && fn_ > 0.0 {
            -vt * (self.friction * fn_ / speed.max(self.slip_velocity))
        } else {
            Vector3::zeros()
        };
        ContactForce {
            force: n * fn_ + friction,
            normal_force: fn_,
            penetration: delta,
            in_contact: fn_ > 0.0 || (self.bilateral && delta != 0.0),
        }
    }
}

/// The 1-dof plant of sections B.10 and B.14: a mass m, viscous friction D (always acting, the
/// digest's first damper placement), pushed by a force f towards a wall at `wall` of stiffness
/// k_e and damping D_e (acting in contact only): `m xdd = f - D xdot - f_e - f_per`, with
/// `f_e = max(0, k_e (x - wall) + D_e xdot)` while `x > wall` (bilateral: without the max and
/// the gap). Fixed-step RK4, the applied force held over each step.
#[derive(Debug, Clone, PartialEq)]
pub struct MassContact1d {
    /// m (kg).
    pub mass: f64,
    /// D (N s/m), always acting.
    pub viscous: f64,
    /// Wall position (m); contact for x > wall.
    pub wall: f64,
    /// k_e (N/m).
    pub stiffness: f64,
    /// D_e (N s/m), in contact only.
    pub wall_damping: f64,
    /// A bilateral spring (the linear analyses).
    pub bilateral: bool,
    /// Physics step (s).
    pub dt: f64,
    x: f64,
    v: f64,
    time: f64,
    first_contact: Option<(f64, f64)>,
    peak_force: f64,
    contact_losses: u32,
    in_contact: bool,
}

impl MassContact1d {
    /// A plant at rest at x = 0.
    pub fn new(
        mass: f64,
        viscous: f64,
        wall: f64,
        stiffness: f64,
        wall_damping: f64,
        dt: f64,
    ) -> Result<Self, ContactError> {
        positive("mass", mass, false)?;
        positive("viscous", viscous, true)?;
        positive("stiffness", stiffness, false)?;
        positive("wall_damping", wall_damping, true)?;
        positive("dt", dt, false)?;
        if !wall.is_finite() {
            return Err(ContactError::Parameter { name: "wall", value: wall, problem: "finite" });
        }
        let bound = max_step(stiffness, mass);
        if dt > bound {
            return Err(ContactError::StiffStep { dt, stiffness, mass, bound });
        }
        Ok(Self {
            mass,
            viscous,
            wall,
            stiffness,
            wall_damping,
            bilateral: false,
            dt,
            x: 0.0,
            v: 0.0,
            time: 0.0,
            first_contact: None,
            peak_force: 0.0,
            contact_losses: 0,
            in_contact: false,
        })
    }

    /// The same plant with a bilateral spring.
    pub fn bilateral(mut self) -> Self {
        self.bilateral = true;
        self
    }

    /// Sets the state.
    pub fn set_state(&mut self, x: f64, v: f64) {
        self.x = x;
        self.v = v;
        self.in_contact = self.contact_force_at(x, v) > 0.0;
    }

    /// The environment force f_e at (x, v) (positive pushes the mass back).
    pub fn contact_force_at(&self, x: f64, v: f64) -> f64 {
        let delta = x - self.wall;
        if self.bilateral {
            return self.stiffness * delta + self.wall_damping * v;
        }
        if delta <= 0.0 {
            return 0.0;
        }
        (self.stiffness * delta + self.wall_damping * v).max(0.0)
    }

    /// The current contact force f_e (what a force sensor at the wall reads).
    pub fn contact_force(&self) -> f64 {
        self.contact_force_at(self.x, self.v)
    }

    /// The spring part `k_e (x - wall)` of the contact force (zero out of contact).
    pub fn spring_force(&self) -> f64 {
        let delta = self.x - self.wall;
        if self.bilateral || delta > 0.0 { self.stiffness * delta } else { 0.0 }
    }

    fn acceleration(&self, x: f64, v: f64, f: f64) -> f64 {
        (f - self.viscous * v - self.contact_force_at(x, v)) / self.mass
    }

    /// One RK4 step under the applied force `f` (disturbances included by the caller: pass
    /// `f - f_per`).
    pub fn step(&mut self, f: f64) {
        let (x, v, h) = (self.x, self.v, self.dt);
        let a1 = self.acceleration(x, v, f);
        let (x2, v2) = (x + 0.5 * h * v, v + 0.5 * h * a1);
        let a2 = self.acceleration(x2, v2, f);
        let (x3, v3) = (x + 0.5 * h * v2, v + 0.5 * h * a2);
        let a3 = self.acceleration(x3, v3, f);
        let (x4, v4) = (x + h * v3, v + h * a3);
        let a4 = self.acceleration(x4, v4, f);
        let x_new = x + h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4);
        let v_new = v + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
        // Contact events: the first crossing of the wall, located by linear interpolation.
        if self.first_contact.is_none() && x <= self.wall && x_new > self.wall {
            let s = (self.wall - x) / (x_new - x);
            self.first_contact = Some((self.time + s * h, v + s * (v_new - v)));
        }
        self.x = x_new;
        self.v = v_new;
        self.time += h;
        let touching = self.contact_force() > 0.0;
        if self.in_contact && !touching {
            self.contact_losses += 1;
        }
        self.in_contact = touching;
        self.peak_force = self.peak_force.max(self.spring_force());
    }

    /// Runs the controller `control` every `period` (a whole number of physics steps) for
    /// `duration`: `control(time, x, v, f_e)` returns the applied force, held in between (ZOH).
    pub fn run(
        &mut self,
        period: f64,
        duration: f64,
        mut control: impl FnMut(f64, f64, f64, f64) -> f64,
    ) -> Result<(), ContactError> {
        let sub = (period / self.dt).round();
        if !(sub >= 1.0 && (sub * self.dt - period).abs() <= 1e-9 * period) {
            return Err(ContactError::Parameter {
                name: "period",
                value: period,
                problem: "must be a whole number of physics steps",
            });
        }
        let cycles = (duration / period).round() as u64;
        for _ in 0..cycles {
            let f = control(self.time, self.x, self.v, self.contact_force());
            for _ in 0..sub as u64 {
                self.step(f);
            }
        }
        Ok(())
    }

    /// Position x (m).
    pub fn position(&self) -> f64 {
        self.x
    }

    /// Velocity xdot (m/s).
    pub fn velocity(&self) -> f64 {
        self.v
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The time and speed of the first contact with the wall.
    pub fn first_contact(&self) -> Option<(f64, f64)> {
        self.first_contact
    }

    /// The largest spring force `k_e (x - wall)` seen so far (N).
    pub fn peak_force(&self) -> f64 {
        self.peak_force
    }

    /// How many times contact was lost after being made.
    pub fn contact_losses(&self) -> u32 {
        self.contact_losses
    }
}

/// A simulated wrist force/torque sensor between the flange and the tool.
///
/// The sensor reads the wrench the tool exerts on it, in its own frame at its origin:
/// `W_s = W(m g at the tool's centre of mass) + W(f_env at the contact point)` (the tool taken
/// as quasi-static). [`WrenchSensor::measure`] adds Gaussian noise, subtracts the tool's weight
/// (gravity compensation), low-pass filters (first order, time constant `filter_time`), and
/// returns F, the wrench the robot exerts on the environment, expressed in world axes about the
/// tool origin (the control frame of the task-space laws).
#[derive(Debug, Clone)]
pub struct WrenchSensor {
    /// The sensor frame in the flange frame R_n.
    pub flange_from_sensor: Pose,
    /// Tool mass (kg) beyond the sensor.
    pub tool_mass: f64,
    /// Tool centre of mass in the sensor frame (m).
    pub tool_com: Vector3<f64>,
    /// First-order filter time constant (s); 0: no filter.
    pub filter_time: f64,
    /// Noise standard deviations: force (N), torque (N m).
    pub noise: (f64, f64),
    rng: ChaCha8Rng,
    filtered: Option<Wrench>,
    raw: Wrench,
}

impl WrenchSensor {
    /// An ideal sensor at the flange (no tool mass, no noise, no filter).
    pub fn ideal() -> Self {
        Self {
            flange_from_sensor: Pose::identity(),
            tool_mass: 0.0,
            tool_com: Vector3::zeros(),
            filter_time: 0.0,
            noise: (0.0, 0.0),
            rng: ChaCha8Rng::seed_from_u64(0),
            filtered: None,
            raw: Wrench::zeros(),
        }
    }

    /// The same sensor with a tool of mass `mass` (centre of mass `com`, sensor frame).
    pub fn with_tool(mut self, mass: f64, com: Vector3<f64>) -> Result<Self, ContactError> {
        positive("tool_mass", mass, true)?;
        self.tool_mass = mass;
        self.tool_com = com;
        Ok(self)
    }

    /// The same sensor with noise (standard deviations) from a seeded generator.
    pub fn with_noise(mut self, force: f64, torque: f64, seed: u64) -> Result<Self, ContactError> {
        positive("noise force", force, true)?;
        positive("noise torque", torque, true)?;
        self.noise = (force, torque);
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        Ok(self)
    }

    /// The same sensor with a first-order filter of time constant `tau` (s).
    pub fn with_filter(mut self, tau: f64) -> Result<Self, ContactError> {
        positive("filter_time", tau, true)?;
        self.filter_time = tau;
        Ok(self)
    }

    /// The same sensor mounted at `flange_from_sensor`.
    pub fn mounted_at(mut self, flange_from_sensor: Pose) -> Self {
        self.flange_from_sensor = flange_from_sensor;
        self
    }

    /// The weight of the tool as a wrench in the sensor frame (about its origin).
    fn tool_weight(&self, world_from_sensor: &Pose, gravity: &Vector3<f64>) -> Wrench {
        let g = world_from_sensor.rotation.inverse_transform_vector(gravity) * self.tool_mass;
        let m = self.tool_com.cross(&g);
        Wrench::new(g.x, g.y, g.z, m.x, m.y, m.z)
    }

    fn gaussian(&mut self) -> f64 {
        // Box-Muller
        let u1: f64 = self.rng.random::<f64>().max(f64::MIN_POSITIVE);
        let u2: f64 = self.rng.random::<f64>();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// The raw reading of the last [`WrenchSensor::measure`] (sensor frame, noise and tool
    /// weight included).
    pub fn raw(&self) -> &Wrench {
        &self.raw
    }

    /// One sample, `dt` after the previous one: the environment's force `force_on_tool` (world
    /// frame) acts at the tool origin, the robot's flange is at `world_from_flange`, the tool
    /// frame at `world_from_tool`, gravity is `gravity` (world). Returns F (robot on the
    /// environment) in world axes about the tool origin.
    pub fn measure(
        &mut self,
        world_from_flange: &Pose,
        world_from_tool: &Pose,
        force_on_tool: &Vector3<f64>,
        gravity: &Vector3<f64>,
        dt: f64,
    ) -> Wrench {
        let world_from_sensor = world_from_flange * self.flange_from_sensor;
        // The environment's force as a wrench at the tool origin, in the sensor frame.
        let at_tool = Pose::from_parts(
            Translation3::from(world_from_tool.translation.vector),
            kinesight_spatial::Rotation::identity(),
        );
        let sensor_from_at_tool = world_from_sensor.inverse() * at_tool;
        let env = wrench_transform(&sensor_from_at_tool)
            * Wrench::new(force_on_tool.x, force_on_tool.y, force_on_tool.z, 0.0, 0.0, 0.0);
        let weight = self.tool_weight(&world_from_sensor, gravity);
        let mut raw = env + weight;
        let (sf, st) = self.noise;
        if sf > 0.0 || st > 0.0 {
            for i in 0..6 {
                let s = if i < 3 { sf } else { st };
                raw[i] += s * self.gaussian();
            }
        }
        self.raw = raw;
        // Gravity compensation, then the frame change to world axes at the tool origin, and the
        // sign change: the robot's wrench on the environment is minus the environment's.
        let compensated = raw - weight;
        let at_tool_from_sensor = at_tool.inverse() * world_from_sensor;
        let f = -(wrench_transform(&at_tool_from_sensor) * compensated);
        let out = match self.filtered {
            Some(prev) if self.filter_time > 0.0 => {
                let a = dt / (self.filter_time + dt);
                prev + (f - prev) * a
            }
            _ => f,
        };
        self.filtered = Some(out);
        out
    }
}

/// An arm plant touching planes at its tool point, the controller's torque held over
/// `substeps` physics steps (ZOH).
#[derive(Debug, Clone)]
pub struct ContactSimulation {
    plant: Plant,
    planes: Vec<Plane>,
    /// The wrist sensor.
    pub sensor: WrenchSensor,
    substeps: u32,
    kinematics: KinematicsData,
    force: Vector3<f64>,
    normal_forces: Vec<f64>,
    measured: Wrench,
    peak_normal_force: f64,
}

impl ContactSimulation {
    /// A simulation of `plant` against `planes`, the controller running every `control_period`
    /// (a whole number of plant steps). Refuses a plant step too long for the stiffest plane
    /// (see [`max_step`]), with the effective mass along each normal taken from the
    /// operational-space inertia at the plant's current configuration.
    pub fn new(
        plant: Plant,
        planes: Vec<Plane>,
        sensor: WrenchSensor,
        control_period: f64,
    ) -> Result<Self, ContactError> {
        let dt = plant.dt();
        let sub = (control_period / dt).round();
        if !(sub >= 1.0 && (sub * dt - control_period).abs() <= 1e-9 * control_period) {
            return Err(ContactError::Parameter {
                name: "control_period",
                value: control_period,
                problem: "must be a whole number of plant steps",
            });
        }
        let model = plant.model();
        let mut kinematics = model.kinematics_data();
        let mut data = model.dynamics_data();
        let q: Vec<f64> = plant.state().q.iter().copied().collect();
        if let Ok(lambda) =
            model.operational_space_inertia(&q, &mut kinematics, &mut data, Frame::World)
            && let Some(inv) = lambda.try_inverse()
        {
            for plane in &planes {
                let n = plane.normal.into_inner();
                let n6 = Vector6::new(n.x, n.y, n.z, 0.0, 0.0, 0.0);
                let mass = 1.0 / n6.dot(&(inv * n6));
                let bound = max_step(plane.stiffness, mass);
                if dt > bound {
                    return Err(ContactError::StiffStep {
                        dt,
                        stiffness: plane.stiffness,
                        mass,
                        bound,
                    });
                }
            }
        }
        let count = planes.len();
        let mut sim = Self {
            plant,
            planes,
            sensor,
            substeps: sub as u32,
            kinematics,
            force: Vector3::zeros(),
            normal_forces: vec![0.0; count],
            measured: Wrench::zeros(),
            peak_normal_force: 0.0,
        };
        sim.contact()?;
        Ok(sim)
    }

    /// The contact force on the tool at the plant's current state (and the per-plane normal
    /// forces), from the tool point's position and velocity.
    fn contact(&mut self) -> Result<(), ContactError> {
        let model = self.plant.model();
        let state = self.plant.state();
        model.jacobian(state.q.as_slice(), &mut self.kinematics, Frame::World)?;
        let p = self.kinematics.world_from_tool.translation.vector;
        let v = self.kinematics.jacobian.fixed_rows::<3>(0) * &state.qd;
        let mut total = Vector3::zeros();
        for (plane, fn_) in self.planes.iter().zip(self.normal_forces.iter_mut()) {
            let c = plane.force(&p, &v);
            total += c.force;
            *fn_ = c.normal_force;
            self.peak_normal_force = self.peak_normal_force.max(c.normal_force);
        }
        self.force = total;
        Ok(())
    }

    /// One controller period under `tau` (held over the physics steps); then the sensor
    /// samples once.
    pub fn step(&mut self, tau: &[f64]) -> Result<&JointState, ContactError> {
        for _ in 0..self.substeps {
            // The wrench the tool exerts on the environment, in the tool frame at its origin.
            let r = self.kinematics.world_from_tool.rotation;
            let f = r.inverse_transform_vector(&-self.force);
            let wrench = Wrench::new(f.x, f.y, f.z, 0.0, 0.0, 0.0);
            self.plant.step_with_wrench(tau, Some(&wrench))?;
            self.contact()?;
        }
        let model = self.plant.model();
        let flange = self.kinematics.world_from_link[model.dof() - 1];
        let period = self.plant.dt() * f64::from(self.substeps);
        self.measured = self.sensor.measure(
            &flange,
            &self.kinematics.world_from_tool,
            &self.force,
            &model.gravity,
            period,
        );
        Ok(self.plant.state())
    }

    /// The plant.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// Mutable access to the plant (e.g. to set its state; call [`ContactSimulation::refresh`]
    /// afterwards).
    pub fn plant_mut(&mut self) -> &mut Plant {
        &mut self.plant
    }

    /// Recomputes the contact force after the plant's state was changed from outside.
    pub fn refresh(&mut self) -> Result<(), ContactError> {
        self.contact()
    }

    /// The force the environment exerts on the tool now (world frame).
    pub fn force_on_tool(&self) -> &Vector3<f64> {
        &self.force
    }

    /// The true wrench the robot exerts on the environment, world axes about the tool origin.
    pub fn true_wrench(&self) -> Wrench {
        Wrench::new(-self.force.x, -self.force.y, -self.force.z, 0.0, 0.0, 0.0)
    }

    /// The sensor's last output (robot on environment, world axes about the tool origin).
    pub fn measured_wrench(&self) -> &Wrench {
        &self.measured
    }

    /// The normal force of each plane now.
    pub fn normal_forces(&self) -> &[f64] {
        &self.normal_forces
    }

    /// The largest normal force seen at any physics step (N).
    pub fn peak_normal_force(&self) -> f64 {
        self.peak_normal_force
    }

    /// Resets the peak normal force record.
    pub fn reset_peak(&mut self) {
        self.peak_normal_force = 0.0;
    }

    /// The tool pose at the current state.
    pub fn tool_pose(&self) -> &Pose {
        &self.kinematics.world_from_tool
    }

    /// The controller period (s).
    pub fn control_period(&self) -> f64 {
        self.plant.dt() * f64::from(self.substeps)
    }

    /// The robot model the plant integrates.
    pub fn model(&self) -> &Robot {
        self.plant.model()
    }
}
