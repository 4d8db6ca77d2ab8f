//! Named per-particle fields: state that solvers and models register on the fluid, so that
//! it follows every reorder and removal, and that exporters write by name.

use crate::error::SimError;
use crate::real::{Real, Vec3};

/// Whether a field holds one scalar or one 3-vector per particle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FieldKind {
    /// One [`Real`] per particle.
    Scalar,
    /// One [`Vec3`] per particle.
    Vector,
}

impl FieldKind {
    /// `scalar` or `vector`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Scalar => "scalar",
            Self::Vector => "vector",
        }
    }
}

/// A handle to a registered field; stable for the life of the [`FieldStore`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct FieldId {
    index: usize,
    kind: FieldKind,
}

impl FieldId {
    /// The field's kind.
    pub fn kind(&self) -> FieldKind {
        self.kind
    }
}

/// A read-only view of one field's data.
#[derive(Clone, Copy, Debug)]
pub enum FieldView<'a> {
    /// Scalar data, one value per particle.
    Scalar(&'a [Real]),
    /// Vector data, one value per particle.
    Vector(&'a [Vec3]),
}

/// A field by name, as exporters see it.
#[derive(Clone, Copy, Debug)]
pub struct NamedField<'a> {
    /// The field's name (`vorticity`, `micro_rotation`, ...).
    pub name: &'a str,
    /// Its data.
    pub data: FieldView<'a>,
}

#[derive(Clone, Debug)]
enum FieldData {
    Scalar(Vec<Real>),
    Vector(Vec<Vec3>),
}

/// Extra per-particle arrays, registered by name. Every array has the fluid's length; the
/// fluid permutes and compacts them with its own arrays.
#[derive(Clone, Debug, Default)]
pub struct FieldStore {
    names: Vec<String>,
    data: Vec<FieldData>,
}

impl FieldStore {
    /// Registers a field of `len` zeros, or returns the existing field of that name and kind;
    /// the name registered with the other kind is [`SimError::FieldKindConflict`].
    pub(crate) fn register(&mut self, name: &str, kind: FieldKind, len: usize) -> Result<FieldId, SimError> {
        if let Some(existing) = self.find(name) {
            if existing.kind == kind {
                return Ok(existing);
            }
            return Err(SimError::FieldKindConflict {
                name: name.to_owned(),
                registered: existing.kind.name(),
                requested: kind.name(),
            });
        }
        self.names.push(name.to_owned());
        self.data.push(match kind {
            FieldKind::Scalar => FieldData::Scalar(vec![0.0; len]),
            FieldKind::Vector => FieldData::Vector(vec![Vec3::zeros(); len]),
        });
        Ok(FieldId {
            index: self.names.len() - 1,
            kind,
        })
    }

    /// The id of a field by name.
    pub fn find(&self, name: &str) -> Option<FieldId> {
        let index = self.names.iter().position(|n| n == name)?;
        let kind = match self.data[index] {
            FieldData::Scalar(_) => FieldKind::Scalar,
            FieldData::Vector(_) => FieldKind::Vector,
        };
        Some(FieldId { index, kind })
    }

    /// A scalar field's data. Panics only on an id from another store (a programming error).
    pub fn scalar(&self, id: FieldId) -> &[Real] {
        match &self.data[id.index] {
            FieldData::Scalar(v) => v,
            FieldData::Vector(_) => panic!("field {} is a vector field", self.names[id.index]),
        }
    }

    /// A scalar field's data, mutable.
    pub fn scalar_mut(&mut self, id: FieldId) -> &mut [Real] {
        match &mut self.data[id.index] {
            FieldData::Scalar(v) => v,
            FieldData::Vector(_) => panic!("field {} is a vector field", self.names[id.index]),
        }
    }

    /// A vector field's data.
    pub fn vector(&self, id: FieldId) -> &[Vec3] {
        match &self.data[id.index] {
            FieldData::Vector(v) => v,
            FieldData::Scalar(_) => panic!("field {} is a scalar field", self.names[id.index]),
        }
    }

    /// A vector field's data, mutable.
    pub fn vector_mut(&mut self, id: FieldId) -> &mut [Vec3] {
        match &mut self.data[id.index] {
            FieldData::Vector(v) => v,
            FieldData::Scalar(_) => panic!("field {} is a scalar field", self.names[id.index]),
        }
    }

    /// Every field by name, in registration order.
    pub fn named(&self) -> Vec<NamedField<'_>> {
        self.names
            .iter()
            .zip(&self.data)
            .map(|(name, data)| NamedField {
                name,
                data: match data {
                    FieldData::Scalar(v) => FieldView::Scalar(v),
                    FieldData::Vector(v) => FieldView::Vector(v),
                },
            })
            .collect()
    }

    /// The number of registered fields.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether no field is registered.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Writes every field (name, kind, data) for a checkpoint.
    pub(crate) fn save_state(&self, out: &mut crate::StateWriter) {
        out.usize(self.names.len());
        for (name, data) in self.names.iter().zip(&self.data) {
            out.str(name);
            match data {
                FieldData::Scalar(v) => {
                    out.u8(0);
                    out.reals(v);
                }
                FieldData::Vector(v) => {
                    out.u8(1);
                    out.vec3s(v);
                }
            }
        }
    }

    /// Reads what [`FieldStore::save_state`] wrote into the fields registered here: the
    /// same names, kinds and order (a fluid whose plugins were built from the same scene),
    /// each `len` long.
    pub(crate) fn restore_state(&mut self, state: &mut crate::StateReader<'_>, len: usize) -> Result<(), SimError> {
        let mismatch = |reason: String| SimError::Checkpoint {
            section: "fluid fields",
            reason,
        };
        let count = state.usize()?;
        if count != self.names.len() {
            return Err(mismatch(format!(
                "{count} fields, but this run registers {} ({})",
                self.names.len(),
                self.names.join(", ")
            )));
        }
        for (name, data) in self.names.iter().zip(&mut self.data) {
            let saved = state.string()?;
            if &saved != name {
                return Err(mismatch(format!("field `{saved}` where this run has `{name}`")));
            }
            let kind = state.u8()?;
            match (kind, data) {
                (0, FieldData::Scalar(v)) => *v = state.reals()?,
                (1, FieldData::Vector(v)) => *v = state.vec3s()?,
                _ => return Err(mismatch(format!("field `{name}` saved with another kind"))),
            }
        }
        for (name, data) in self.names.iter().zip(&self.data) {
            let n = match data {
                FieldData::Scalar(v) => v.len(),
                FieldData::Vector(v) => v.len(),
            };
            if n != len {
                return Err(mismatch(format!("field `{name}` holds {n} values for {len} particles")));
            }
        }
        Ok(())
    }

    /// Applies `new[i] = old[perm[i]]` to every field, through the fluid's own scratch
    /// buffers (one per element type, shared with the fluid's arrays, so that registered
    /// fields add no scratch of their own).
    pub(crate) fn permute(&mut self, perm: &[u32], scalar_scratch: &mut Vec<Real>, vector_scratch: &mut Vec<Vec3>) {
        for data in &mut self.data {
            match data {
                FieldData::Scalar(v) => permute_into(v, perm, scalar_scratch),
                FieldData::Vector(v) => permute_into(v, perm, vector_scratch),
            }
        }
    }

    /// Keeps the particles whose `keep` flag is set, in order.
    pub(crate) fn retain(&mut self, keep: &[bool]) {
        for data in &mut self.data {
            match data {
                FieldData::Scalar(v) => retain_flags(v, keep),
                FieldData::Vector(v) => retain_flags(v, keep),
            }
        }
    }

    /// Appends `count` zero entries to every field (new particles).
    pub(crate) fn extend_zeros(&mut self, count: usize) {
        for data in &mut self.data {
            match data {
                FieldData::Scalar(v) => v.resize(v.len() + count, 0.0),
                FieldData::Vector(v) => v.resize(v.len() + count, Vec3::zeros()),
            }
        }
    }
}

/// `data[i] <- data[perm[i]]` through a reusable scratch buffer (no allocation once the
/// scratch has grown to the particle count).
pub(crate) fn permute_into<T: Copy + Send + Sync>(data: &mut Vec<T>, perm: &[u32], scratch: &mut Vec<T>) {
    use rayon::prelude::*;
    scratch.clear();
    scratch.extend_from_slice(data);
    let src: &[T] = scratch;
    data.par_iter_mut()
        .zip(perm.par_iter())
        .for_each(|(d, &p)| *d = src[p as usize]);
}

/// Keeps the entries whose flag is set, preserving order.
pub(crate) fn retain_flags<T>(data: &mut Vec<T>, keep: &[bool]) {
    let mut it = keep.iter();
    data.retain(|_| *it.next().unwrap_or(&true));
}
