//! The particle frame formats `sph run --format` accepts.

use crate::error::SceneError;
use sph_core::Fluid;

/// A particle frame format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameFormat {
    /// Binary little-endian PLY (`frame_NNNNN.ply`, see [`super::ply`]).
    Ply,
}

impl FrameFormat {
    /// Every format, in the order `--format` lists them.
    pub const ALL: [FrameFormat; 1] = [FrameFormat::Ply];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Ply => "ply",
        }
    }

    /// The file extension of a frame.
    pub fn extension(self) -> &'static str {
        match self {
            Self::Ply => "ply",
        }
    }

    /// The bytes of one frame of `fluid`.
    pub fn encode(self, fluid: &Fluid) -> Vec<u8> {
        match self {
            Self::Ply => super::ply::ply_bytes(fluid),
        }
    }

    /// Parses a comma-separated list (`ply`, later `ply,vtk`); duplicates are dropped. An
    /// unknown or empty name is an error naming `key`, the value and the allowed names.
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
            FrameFormat::parse_list("--format", "PLY, ply").unwrap(),
            [FrameFormat::Ply]
        );
        for bad in ["vtkx", "", "ply,"] {
            let e = FrameFormat::parse_list("--format", bad).unwrap_err();
            assert!(e.is_input_error());
            let text = e.to_string();
            assert!(text.contains("--format") && text.contains("ply"), "{text}");
        }
    }
}
