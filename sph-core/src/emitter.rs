//! Inflow: rectangular faces that emit layers of fluid particles on a square lattice
//! ([`Emitter`], [`SimulationConfig::emitters`](crate::SimulationConfig::emitters)), for the
//! open channel ends of the paper's streaming scenes.
//!
//! An emitter's layers are numbered `k = 0, 1, 2, ...`; layer `k` is due once the emitted
//! distance `D(t) = speed (t - start)` reaches `k s` (`s` the lattice spacing), so layer 0
//! leaves the face at the start time. A layer is emitted at the end of the step in which it
//! became due, `D(t) - k s` downstream of the face (where it would be had it left the face
//! exactly when due and moved at the emission speed since), so consecutive layers are one
//! spacing apart whatever the time step, and several layers are emitted in one step if the
//! step moved the fluid more than a spacing. Layers due after the end time are not emitted:
//! over an interval `T` inside `[start, end]` the count is `floor(speed T / s)` layers within
//! one layer. The distance is computed from the simulated time in f64, never accumulated.

use crate::error::SimError;
use crate::fluid::Fluid;
use crate::real::{Real, Vec3};

/// A rectangular inflow face that emits fluid particles along its normal.
///
/// The face is centred at `center_m`, perpendicular to `normal` (the emission direction; any
/// non-zero length, normalised on use), and spans `extent_m[0]` along the first in-plane axis
/// `u` and `extent_m[1]` along the second `v` of [`Emitter::axes`]. Each layer holds
/// `n_u x n_v` particles, `n = max(1, round(extent / s))` per axis, at the centres of the
/// `s x s` cells of a lattice centred on the face (so a face whose extents are multiples of
/// `s` holds `area / s^2` particles, the outer ones `s / 2` inside its edges). New particles
/// move at `speed_m_s * normal`, get fresh ids (continuing after the largest id ever used),
/// the rest density and volume, and zeros in every registered field.
///
/// The step still refuses an empty fluid, so a scene with emitters needs some fluid at its
/// start. Emitted particles are not checked against the boundary: the face belongs where no
/// solid is.
#[derive(Clone, Debug, PartialEq)]
pub struct Emitter {
    /// Centre of the face (m).
    pub center_m: Vec3,
    /// Emission direction (non-zero, finite; normalised on use).
    pub normal: Vec3,
    /// Extents of the face along the in-plane axes `u` and `v` of [`Emitter::axes`] (m, > 0).
    pub extent_m: [Real; 2],
    /// Speed of the emitted particles along the normal (m/s, finite, >= 0; 0 emits nothing).
    pub speed_m_s: Real,
    /// When emission starts (s): layer 0 leaves the face then.
    pub start_s: Real,
    /// When emission ends (s, >= start): no layer due after it is emitted.
    pub end_s: Real,
    /// Lattice spacing within a layer and between layers (m, > 0); `None` (the default):
    /// the fluid's particle spacing `d = 2r`.
    pub spacing_m: Option<Real>,
}

impl Default for Emitter {
    /// A 0.1 m square face at the origin emitting along +x at 1 m/s from t = 0 for ever, at
    /// the particle spacing.
    fn default() -> Self {
        Self {
            center_m: Vec3::zeros(),
            normal: Vec3::x(),
            extent_m: [0.1, 0.1],
            speed_m_s: 1.0,
            start_s: 0.0,
            end_s: Real::INFINITY,
            spacing_m: None,
        }
    }
}

impl Emitter {
    /// The unit normal `n` and the in-plane axes `(u, v)`: `u` is the world axis least aligned
    /// with `n` (the lowest index on ties) projected onto the face and normalised, and
    /// `v = n x u`. For a normal along x the extents lie along y and z; along y, along x and
    /// -z; along z, along x and y.
    pub fn axes(&self) -> (Vec3, Vec3, Vec3) {
        let n = self.normal.normalize();
        let a = n.iamin();
        let mut e = Vec3::zeros();
        e[a] = 1.0;
        let u = (e - n * n.dot(&e)).normalize();
        let v = n.cross(&u);
        (n, u, v)
    }

    /// The lattice spacing for a fluid of particle spacing `particle_spacing_m` (m).
    pub fn spacing(&self, particle_spacing_m: Real) -> Real {
        self.spacing_m.unwrap_or(particle_spacing_m)
    }

    /// Particles per layer along `u` and `v` at spacing `spacing_m`.
    pub fn layer_shape(&self, spacing_m: Real) -> [usize; 2] {
        self.extent_m.map(|e| ((e / spacing_m).round() as usize).max(1))
    }

    /// Checks every value; errors name `{path}.{field}`, the value and what is allowed.
    pub fn validate(&self, path: &str) -> Result<(), SimError> {
        let n = self.normal;
        if !(n.iter().all(|c| c.is_finite()) && n.norm() > 0.0) {
            return Err(SimError::invalid(
                format!("{path}.normal"),
                format!("{:?}", n.as_slice()),
                "a non-zero vector of three finite numbers (the emission direction)",
            ));
        }
        for (k, e) in self.extent_m.iter().enumerate() {
            if !(e.is_finite() && *e > 0.0) {
                return Err(SimError::invalid(
                    format!("{path}.extent_m[{k}]"),
                    e,
                    "a positive, finite extent in metres",
                ));
            }
        }
        if let Some(s) = self.spacing_m
            && !(s.is_finite() && s > 0.0)
        {
            return Err(SimError::invalid(
                format!("{path}.spacing_m"),
                s,
                "a positive, finite spacing in metres (or none: the particle spacing)",
            ));
        }
        if !(self.speed_m_s.is_finite() && self.speed_m_s >= 0.0) {
            return Err(SimError::invalid(
                format!("{path}.speed_m_s"),
                self.speed_m_s,
                "a finite, non-negative speed in m/s",
            ));
        }
        if !self.start_s.is_finite() {
            return Err(SimError::invalid(
                format!("{path}.start_s"),
                self.start_s,
                "a finite time in seconds",
            ));
        }
        if self.end_s.is_nan() || self.end_s < self.start_s {
            return Err(SimError::invalid(
                format!("{path}.end_s"),
                self.end_s,
                format!("a time at or after start_s = {} s (infinity: no end)", self.start_s),
            ));
        }
        Ok(())
    }
}

/// An emitter with its progress: the number of layers emitted so far.
#[derive(Clone, Debug)]
pub(crate) struct EmitterState {
    layers: u64,
}

impl EmitterState {
    pub(crate) fn new() -> Self {
        Self { layers: 0 }
    }

    /// Layers emitted so far (checkpoints).
    pub(crate) fn layers(&self) -> u64 {
        self.layers
    }

    /// An emitter that has emitted `layers` layers (a resumed run).
    pub(crate) fn with_layers(layers: u64) -> Self {
        Self { layers }
    }

    /// Emits every layer of `emitter` due by `time_s` into `fluid`; returns the number of
    /// particles added.
    pub(crate) fn emit(&mut self, emitter: &Emitter, fluid: &mut Fluid, time_s: f64) -> usize {
        let speed = emitter.speed_m_s as f64;
        if speed <= 0.0 || time_s < emitter.start_s as f64 {
            return 0;
        }
        let s = emitter.spacing(fluid.particle_spacing());
        let s64 = s as f64;
        let start = emitter.start_s as f64;
        // Distance travelled since the start, and the distance at which emission ends.
        let travelled = speed * (time_s - start);
        let last = speed * (emitter.end_s as f64 - start);
        let reach = travelled.min(last);
        let (n, u, v) = emitter.axes();
        let [nu, nv] = emitter.layer_shape(s);
        let velocity = n * emitter.speed_m_s;
        let mut added = 0;
        while self.layers as f64 * s64 <= reach {
            let offset = (travelled - self.layers as f64 * s64) as Real;
            let layer_center = emitter.center_m + n * offset;
            for i in 0..nu {
                let a = (i as Real + 0.5 - 0.5 * nu as Real) * s;
                for j in 0..nv {
                    let b = (j as Real + 0.5 - 0.5 * nv as Real) * s;
                    fluid.push(layer_center + u * a + v * b, velocity);
                }
            }
            added += nu * nv;
            self.layers += 1;
        }
        added
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_are_orthonormal_and_axis_aligned_normals_give_axis_aligned_faces() {
        for normal in [Vec3::x(), Vec3::y(), -Vec3::z(), Vec3::new(1.0, 2.0, -0.5)] {
            let e = Emitter {
                normal: normal * 3.0,
                ..Emitter::default()
            };
            let (n, u, v) = e.axes();
            assert!((n.norm() - 1.0).abs() < 1e-6 && (u.norm() - 1.0).abs() < 1e-6);
            assert!(n.dot(&u).abs() < 1e-6 && n.dot(&v).abs() < 1e-6 && u.dot(&v).abs() < 1e-6);
            assert!((n.cross(&u) - v).norm() < 1e-6);
        }
        let e = Emitter::default();
        let (_, u, v) = e.axes();
        assert_eq!((u, v), (Vec3::y(), Vec3::z()));
    }

    #[test]
    fn layers_are_one_spacing_apart_whatever_the_step() {
        let e = Emitter {
            extent_m: [0.04, 0.02],
            ..Emitter::default()
        };
        let mut fluid = Fluid::new(0.01, 1000.0);
        let mut state = EmitterState::new();
        // Uneven steps, one of them longer than a spacing (two layers at once); particles
        // advect before each emission, as in the step.
        let mut t = 0.0;
        for dt in [0.004, 0.013, 0.031, 0.002, 0.019] {
            t += dt;
            for (x, v) in fluid.positions.iter_mut().zip(&fluid.velocities) {
                *x += v * dt as Real;
            }
            state.emit(&e, &mut fluid, t);
        }
        // 1 m/s over 0.069 s at 0.02 m: layers 0..=3, 2 x 1 particles each.
        assert_eq!(state.layers, 4);
        assert_eq!(fluid.len(), 4 * 2);
        let mut xs: Vec<Real> = fluid.positions.iter().map(|p| p.x).collect();
        xs.sort_by(|a, b| b.total_cmp(a));
        xs.dedup();
        assert_eq!(xs.len(), 4);
        // The first layer left at t = 0 and is at 1 m/s x 0.069 s.
        assert!((xs[0] - 0.069).abs() < 1e-6, "{xs:?}");
        for w in xs.windows(2) {
            assert!((w[0] - w[1] - 0.02).abs() < 1e-6, "{xs:?}");
        }
        assert_eq!(fluid.ids, (0..8).collect::<Vec<u32>>());
        // Nothing due after the end time.
        let ended = Emitter {
            end_s: 0.05,
            ..e.clone()
        };
        let mut fluid = Fluid::new(0.01, 1000.0);
        let mut state = EmitterState::new();
        assert_eq!(state.emit(&ended, &mut fluid, 1.0), 3 * 2);
    }
}
