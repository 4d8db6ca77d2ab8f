//! The particle frame formats `sph run --format` accepts.

use super::particle_frame::ParticleFrame;
use crate::error::SceneError;

/// A particle frame format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameFormat {
    /// Binary little-endian PLY (`frame_NNNNN.ply`, see [`super::ply`]).
    Ply,
    /// VTK's XML unstructured grid for ParaView (`frame_NNNNN.vtu`, with a `.pvd` collection
    /// of the frames' times; see [`super::vtk`]).
    Vtk,
    /// Legacy binary VTK (`frame_NNNNN.vtk`, see [`super::vtk`]).
    VtkLegacy,
    /// Houdini's classic binary geometry (`frame_NNNNN.bgeo`, see [`super::bgeo`]).
    Bgeo,
    /// The same, gzip-compressed (`frame_NNNNN.bgeo.gz`).
    BgeoGz,
}

impl FrameFormat {
    /// Every format, in the order `--format` lists them.
    pub const ALL: [FrameFormat; 5] = [Self::Ply, Self::Vtk, Self::VtkLegacy, Self::Bgeo, Self::BgeoGz];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Ply => "ply",
            Self::Vtk => "vtk",
            Self::VtkLegacy => "vtk-legacy",
            Self::Bgeo => "bgeo",
            Self::BgeoGz => "bgeo.gz",
        }
    }

    /// The file extension of a frame.
    pub fn extension(self) -> &'static str {
        match self {
            Self::Ply => "ply",
            Self::Vtk => "vtu",
            Self::VtkLegacy => "vtk",
            Self::Bgeo => "bgeo",
            Self::BgeoGz => "bgeo.gz",
        }
    }

    /// The bytes of one frame.
    pub fn encode(self, frame: &ParticleFrame) -> Vec<u8> {
        match self {
            Self::Ply => super::ply::ply_bytes(frame),
            Self::Vtk => super::vtk::vtu_bytes(frame),
            Self::VtkLegacy => super::vtk::legacy_vtk_bytes(frame),
            Self::Bgeo => super::bgeo::bgeo_bytes(frame),
            Self::BgeoGz => super::bgeo::bgeo_gz_bytes(frame),
        }
    }

    /// Parses a comma-separated list (`ply`, `ply,vtk`); duplicates are dropped. An unknown
    /// or empty name is an error naming `key`, the value and the allowed names.
    pub fn parse_list(key: &str, value: &str) -> Result<Vec<FrameFormat>, SceneError> {
        let allowed = || {
            let names: Vec<&str> = Self::ALL.iter().map(|f| f.name()).collect();
            format!("a comma-separated list of {}", names.join(", "))
        };
        let mut formats = Vec::new();
        for name in value.split(',').map(str::trim) {
            let format = Self::ALL
                .into_iter()
                .find(|f| f.name().eq_ignore_ascii_case(name))
                .ok_or_else(|| SceneError::invalid(key, format!("`{value}`"), allowed()))?;
            if !formats.contains(&format) {
                formats.push(format);
            }
        }
        Ok(formats)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_known_names_and_names_the_key_for_others() {
        assert_eq!(FrameFormat::parse_list("--format", "ply").unwrap(), [FrameFormat::Ply]);
        assert_eq!(
            FrameFormat::parse_list("--format", "PLY, ply,vtk,bgeo.gz").unwrap(),
            [FrameFormat::Ply, FrameFormat::Vtk, FrameFormat::BgeoGz]
        );
        for bad in ["vtkx", "", "ply,"] {
            let e = FrameFormat::parse_list("--format", bad).unwrap_err();
            assert!(e.is_input_error());
            let text = e.to_string();
            assert!(text.contains("--format") && text.contains("vtk-legacy"), "{text}");
        }
    }
}
