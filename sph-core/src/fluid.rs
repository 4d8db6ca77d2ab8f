//! Structure-of-arrays storage of the fluid particles.

use crate::error::SimError;
use crate::fields::{FieldId, FieldKind, FieldStore, permute_into, retain_flags};
use crate::real::{Real, Vec3};

/// The fluid phase: one entry per particle in every array (structure of arrays).
///
/// All particles share one mass `m = rho0 V0`; the rest volume `V0` is `0.8 (2r)^3` by default
/// (docs/methods.md section 0), or whatever the scene chose (for example `(2r)^3` where a block must
/// hold an experiment's volume of water).
#[derive(Clone, Debug)]
pub struct Fluid {
    /// Positions x_i (m).
    pub positions: Vec<Vec3>,
    /// Velocities v_i (m/s).
    pub velocities: Vec<Vec3>,
    /// Non-pressure accelerations of the current step (m/s^2).
    pub accelerations: Vec<Vec3>,
    /// Densities rho_i (kg/m^3), current for `positions`.
    pub densities: Vec<Real>,
    /// Volumes V_i = m / rho_i (m^3), set with the densities by
    /// [`crate::operators::compute_densities`]: the operators read `V_j` once per pair, and a
    /// division per pair is what they would otherwise spend most on.
    pub volumes: Vec<Real>,
    /// Stable particle ids: identity across reorders and removals.
    pub ids: Vec<u32>,
    /// Curl of the velocity at the end of the last step (1/s), measured on the pair lists the
    /// next step starts with; what `vorticity_mean` averages and what the particle files carry
    /// as `vorticity`. During a step it still holds that curl of the step's starting state
    /// (under DFSPH, of the velocities before the divergence solve); a turbulence model's
    /// `observe` may read it when the [`StepContext`](crate::StepContext) carries the step's
    /// pair sums (sph-turbulence's vorticity loss does).
    pub vorticity: Vec<Vec3>,
    /// Extra named per-particle state registered by solvers and models.
    pub fields: FieldStore,
    rest_density_kg_m3: Real,
    particle_radius_m: Real,
    particle_mass_kg: Real,
    next_id: u32,
    vec_scratch: Vec<Vec3>,
    real_scratch: Vec<Real>,
    id_scratch: Vec<u32>,
}

impl Fluid {
    /// An empty fluid with the default rest volume `0.8 (2r)^3`.
    pub fn new(particle_radius_m: Real, rest_density_kg_m3: Real) -> Self {
        let d = 2.0 * particle_radius_m;
        Self::with_rest_volume(particle_radius_m, rest_density_kg_m3, 0.8 * d * d * d)
    }

    /// An empty fluid whose particles have rest volume `rest_volume_m3` (mass `rho0 V0`).
    pub fn with_rest_volume(particle_radius_m: Real, rest_density_kg_m3: Real, rest_volume_m3: Real) -> Self {
        Self {
            positions: Vec::new(),
            velocities: Vec::new(),
            accelerations: Vec::new(),
            densities: Vec::new(),
            volumes: Vec::new(),
            ids: Vec::new(),
            vorticity: Vec::new(),
            fields: FieldStore::default(),
            rest_density_kg_m3,
            particle_radius_m,
            particle_mass_kg: rest_density_kg_m3 * rest_volume_m3,
            next_id: 0,
            vec_scratch: Vec::new(),
            real_scratch: Vec::new(),
            id_scratch: Vec::new(),
        }
    }

    /// Adds one particle; new particles get zero in every registered field.
    pub fn push(&mut self, position: Vec3, velocity: Vec3) {
        self.positions.push(position);
        self.velocities.push(velocity);
        self.accelerations.push(Vec3::zeros());
        self.densities.push(self.rest_density_kg_m3);
        self.volumes.push(self.particle_mass_kg / self.rest_density_kg_m3);
        self.vorticity.push(Vec3::zeros());
        self.ids.push(self.next_id);
        self.next_id += 1;
        self.fields.extend_zeros(1);
    }

    /// The id the next added particle gets: one past the largest id ever used (ids are never
    /// reused, also after removals).
    pub fn next_id(&self) -> u32 {
        self.next_id
    }

    /// Makes the next id exceed every id present, for ids written directly into
    /// [`Fluid::ids`]; a no-op for fluids built by [`Fluid::push`].
    pub(crate) fn reserve_ids_after_existing(&mut self) {
        if let Some(max) = self.ids.iter().copied().max() {
            self.next_id = self.next_id.max(max.saturating_add(1));
        }
    }

    /// Writes every per-particle array, the registered fields and the id counter for a
    /// checkpoint.
    pub(crate) fn save_state(&self, out: &mut crate::StateWriter) {
        out.vec3s(&self.positions);
        out.vec3s(&self.velocities);
        out.vec3s(&self.accelerations);
        out.reals(&self.densities);
        out.reals(&self.volumes);
        out.u32s(&self.ids);
        out.vec3s(&self.vorticity);
        out.u32(self.next_id);
        self.fields.save_state(out);
    }

    /// Reads what [`Fluid::save_state`] wrote into this fluid (whose fields were registered
    /// by the same plugins); every array must have the same length.
    pub(crate) fn restore_state(&mut self, state: &mut crate::StateReader<'_>) -> Result<(), SimError> {
        let positions = state.vec3s()?;
        let n = positions.len();
        let velocities = state.vec3s()?;
        let accelerations = state.vec3s()?;
        let densities = state.reals()?;
        let volumes = state.reals()?;
        let ids = state.u32s()?;
        let vorticity = state.vec3s()?;
        let lengths = [
            velocities.len(),
            accelerations.len(),
            densities.len(),
            volumes.len(),
            ids.len(),
            vorticity.len(),
        ];
        if lengths.iter().any(|&l| l != n) {
            return Err(SimError::Checkpoint {
                section: "fluid",
                reason: format!("arrays of different lengths ({n} positions, others {lengths:?})"),
            });
        }
        let next_id = state.u32()?;
        self.fields.restore_state(state, n)?;
        self.positions = positions;
        self.velocities = velocities;
        self.accelerations = accelerations;
        self.densities = densities;
        self.volumes = volumes;
        self.ids = ids;
        self.vorticity = vorticity;
        self.next_id = next_id;
        Ok(())
    }

    /// The number of particles.
    #[inline]
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether the fluid has no particle.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// rho0 (kg/m^3).
    #[inline]
    pub fn rest_density(&self) -> Real {
        self.rest_density_kg_m3
    }

    /// The particle radius r (m).
    #[inline]
    pub fn particle_radius(&self) -> Real {
        self.particle_radius_m
    }

    /// The particle spacing d = 2r (m).
    #[inline]
    pub fn particle_spacing(&self) -> Real {
        2.0 * self.particle_radius_m
    }

    /// The particle mass m (kg).
    #[inline]
    pub fn particle_mass(&self) -> Real {
        self.particle_mass_kg
    }

    /// The rest volume V0 = m / rho0 (m^3).
    #[inline]
    pub fn rest_volume(&self) -> Real {
        self.particle_mass_kg / self.rest_density_kg_m3
    }

    /// The current volume V_i = m / rho_i (m^3).
    #[inline]
    pub fn volume(&self, i: usize) -> Real {
        self.volumes[i]
    }

    /// Registers (or finds) a scalar per-particle field that follows reorders and removals;
    /// a vector field of that name is [`SimError::FieldKindConflict`].
    pub fn register_scalar_field(&mut self, name: &str) -> Result<FieldId, SimError> {
        let n = self.len();
        self.fields.register(name, FieldKind::Scalar, n)
    }

    /// Registers (or finds) a vector per-particle field that follows reorders and removals;
    /// a scalar field of that name is [`SimError::FieldKindConflict`].
    pub fn register_vector_field(&mut self, name: &str) -> Result<FieldId, SimError> {
        let n = self.len();
        self.fields.register(name, FieldKind::Vector, n)
    }

    /// Reorders every per-particle array, registered fields included: `new[i] = old[perm[i]]`.
    /// `perm` must be a permutation of `0..len`.
    pub fn permute(&mut self, perm: &[u32]) {
        debug_assert_eq!(perm.len(), self.len());
        permute_into(&mut self.positions, perm, &mut self.vec_scratch);
        permute_into(&mut self.velocities, perm, &mut self.vec_scratch);
        permute_into(&mut self.accelerations, perm, &mut self.vec_scratch);
        permute_into(&mut self.vorticity, perm, &mut self.vec_scratch);
        permute_into(&mut self.densities, perm, &mut self.real_scratch);
        permute_into(&mut self.volumes, perm, &mut self.real_scratch);
        permute_into(&mut self.ids, perm, &mut self.id_scratch);
        self.fields.permute(perm, &mut self.real_scratch, &mut self.vec_scratch);
    }

    /// Removes the particles whose `keep` flag is false from every array, preserving order.
    pub fn retain(&mut self, keep: &[bool]) {
        debug_assert_eq!(keep.len(), self.len());
        retain_flags(&mut self.positions, keep);
        retain_flags(&mut self.velocities, keep);
        retain_flags(&mut self.accelerations, keep);
        retain_flags(&mut self.vorticity, keep);
        retain_flags(&mut self.densities, keep);
        retain_flags(&mut self.volumes, keep);
        retain_flags(&mut self.ids, keep);
        self.fields.retain(keep);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permutation_moves_every_array_and_registered_field() {
        let mut f = Fluid::new(0.01, 1000.0);
        let w = f.register_vector_field("micro_rotation").unwrap();
        let s = f.register_scalar_field("tag").unwrap();
        for i in 0..5 {
            f.push(Vec3::new(i as Real, 0.0, 0.0), Vec3::new(0.0, i as Real, 0.0));
        }
        for i in 0..5 {
            f.fields.vector_mut(w)[i] = Vec3::new(0.0, 0.0, 10.0 * i as Real);
            f.fields.scalar_mut(s)[i] = i as Real;
        }
        let perm = [3u32, 0, 4, 1, 2];
        f.permute(&perm);
        for (new, &old) in perm.iter().enumerate() {
            assert_eq!(f.ids[new], old);
            assert_eq!(f.positions[new].x, old as Real);
            assert_eq!(f.velocities[new].y, old as Real);
            assert_eq!(f.fields.vector(w)[new].z, 10.0 * old as Real);
            assert_eq!(f.fields.scalar(s)[new], old as Real);
        }
        f.retain(&[true, false, true, true, false]);
        assert_eq!(f.ids, vec![3, 4, 1]);
        assert_eq!(f.fields.scalar(s), &[3.0, 4.0, 1.0]);
        assert_eq!(f.fields.vector(w).len(), 3);
    }

    #[test]
    fn registering_twice_returns_the_same_field() {
        let mut f = Fluid::new(0.01, 1000.0);
        let a = f.register_scalar_field("x").unwrap();
        let b = f.register_scalar_field("x").unwrap();
        assert_eq!(a, b);
        assert_eq!(f.fields.len(), 1);
    }

    #[test]
    fn registering_a_name_again_with_the_other_kind_is_an_error() {
        let mut f = Fluid::new(0.01, 1000.0);
        f.register_scalar_field("pressure").unwrap();
        let e = f.register_vector_field("pressure").unwrap_err();
        assert!(matches!(e, SimError::FieldKindConflict { .. }), "{e}");
        let text = e.to_string();
        assert!(
            text.contains("`pressure`") && text.contains("scalar") && text.contains("vector"),
            "{text}"
        );
        assert_eq!(f.fields.len(), 1, "nothing was registered");
        f.register_vector_field("spin").unwrap();
        assert!(f.register_scalar_field("spin").is_err());
    }
}
