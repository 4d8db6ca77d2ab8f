//! The method registry: pressure solvers and turbulence models by name, each with its
//! parameter type. Built-in methods are registered by [`MethodRegistry::with_builtins`]; a
//! downstream crate registers its own with [`MethodRegistry::register_pressure`] or
//! [`MethodRegistry::register_turbulence`] and selects them from scene files and the
//! command line exactly like ours.

use crate::error::{SceneError, parse_error};
use crate::scene::MethodSpec;
use serde::Serialize;
use serde::de::DeserializeOwned;
use sph_core::{PressureSolver, SimError, TurbulenceModel};
use std::collections::BTreeMap;

type Factory<T> = Box<dyn Fn(&MethodSpec, &str) -> Result<(Box<T>, MethodSpec), SceneError> + Send + Sync>;

struct Entry<T: ?Sized> {
    description: String,
    factory: Factory<T>,
}

/// Pressure solvers and turbulence models by registry name.
pub struct MethodRegistry {
    pressure: BTreeMap<String, Entry<dyn PressureSolver>>,
    turbulence: BTreeMap<String, Entry<dyn TurbulenceModel>>,
}

impl std::fmt::Debug for MethodRegistry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MethodRegistry")
            .field("pressure", &self.pressure.keys().collect::<Vec<_>>())
            .field("turbulence", &self.turbulence.keys().collect::<Vec<_>>())
            .finish()
    }
}

impl Default for MethodRegistry {
    fn default() -> Self {
        Self::with_builtins()
    }
}

/// Deserialises a method's parameters (the spec's keys other than `type`), with errors
/// naming `path.key`, and gives back the parameters with every default filled in.
fn parse_params<P: DeserializeOwned + Serialize>(spec: &MethodSpec, path: &str) -> Result<(P, MethodSpec), SceneError> {
    let value = serde_json::Value::Object(spec.params.clone());
    let params: P = serde_path_to_error::deserialize(value).map_err(|e| {
        let mut err = parse_error("scene", e);
        if let SceneError::Parse { key, .. } = &mut err {
            *key = if key == "." {
                path.to_owned()
            } else {
                format!("{path}.{key}")
            };
        }
        err
    })?;
    let filled = match serde_json::to_value(&params) {
        Ok(serde_json::Value::Object(map)) => map,
        _ => serde_json::Map::new(),
    };
    Ok((
        params,
        MethodSpec {
            kind: spec.kind.clone(),
            params: filled,
        },
    ))
}

impl MethodRegistry {
    /// A registry with no methods.
    pub fn empty() -> Self {
        Self {
            pressure: BTreeMap::new(),
            turbulence: BTreeMap::new(),
        }
    }

    /// Registers a pressure solver under `name`. `build` receives the parsed parameters and
    /// the key path of the method (`pressure`) for its error messages.
    pub fn register_pressure<P, F>(&mut self, name: &str, description: &str, build: F)
    where
        P: DeserializeOwned + Serialize + 'static,
        F: Fn(P, &str) -> Result<Box<dyn PressureSolver>, SimError> + Send + Sync + 'static,
    {
        let factory: Factory<dyn PressureSolver> = Box::new(move |spec, path| {
            let (params, resolved) = parse_params::<P>(spec, path)?;
            Ok((build(params, path)?, resolved))
        });
        self.pressure.insert(
            name.to_owned(),
            Entry {
                description: description.to_owned(),
                factory,
            },
        );
    }

    /// Registers a turbulence model under `name`.
    pub fn register_turbulence<P, F>(&mut self, name: &str, description: &str, build: F)
    where
        P: DeserializeOwned + Serialize + 'static,
        F: Fn(P, &str) -> Result<Box<dyn TurbulenceModel>, SimError> + Send + Sync + 'static,
    {
        let factory: Factory<dyn TurbulenceModel> = Box::new(move |spec, path| {
            let (params, resolved) = parse_params::<P>(spec, path)?;
            Ok((build(params, path)?, resolved))
        });
        self.turbulence.insert(
            name.to_owned(),
            Entry {
                description: description.to_owned(),
                factory,
            },
        );
    }

    /// Builds the pressure solver of a spec; returns it with the spec's defaults filled in.
    pub fn build_pressure(
        &self,
        spec: &MethodSpec,
        path: &str,
    ) -> Result<(Box<dyn PressureSolver>, MethodSpec), SceneError> {
        let entry = self.pressure.get(&spec.kind).ok_or_else(|| SceneError::UnknownMethod {
            kind: "pressure solver",
            name: spec.kind.clone(),
            field: format!("{path}.type"),
            known: self.pressure_names(),
        })?;
        (entry.factory)(spec, path)
    }

    /// Builds the turbulence model of a spec; returns it with the spec's defaults filled in.
    pub fn build_turbulence(
        &self,
        spec: &MethodSpec,
        path: &str,
    ) -> Result<(Box<dyn TurbulenceModel>, MethodSpec), SceneError> {
        let entry = self
            .turbulence
            .get(&spec.kind)
            .ok_or_else(|| SceneError::UnknownMethod {
                kind: "turbulence model",
                name: spec.kind.clone(),
                field: format!("{path}.type"),
                known: self.turbulence_names(),
            })?;
        (entry.factory)(spec, path)
    }

    /// Registered pressure solver names, sorted.
    pub fn pressure_names(&self) -> Vec<String> {
        self.pressure.keys().cloned().collect()
    }

    /// Registered turbulence model names, sorted.
    pub fn turbulence_names(&self) -> Vec<String> {
        self.turbulence.keys().cloned().collect()
    }

    /// `(name, description)` of every pressure solver.
    pub fn pressure_descriptions(&self) -> Vec<(String, String)> {
        self.pressure
            .iter()
            .map(|(k, e)| (k.clone(), e.description.clone()))
            .collect()
    }

    /// `(name, description)` of every turbulence model.
    pub fn turbulence_descriptions(&self) -> Vec<(String, String)> {
        self.turbulence
            .iter()
            .map(|(k, e)| (k.clone(), e.description.clone()))
            .collect()
    }
}
