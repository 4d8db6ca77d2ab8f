//! The VTK frames read by a reader this project did not write: meshio (Python), through
//! `.ci/read_vtk_frames.py`. `.ci/run` installs meshio with pip and sets
//! `SPH_REQUIRE_MESHIO=1`, so that there the test fails when meshio is missing; elsewhere it
//! is skipped with a note when `python3 -c "import meshio"` fails.

use sph_core::{Fluid, Vec3};
use sph_scenes::output::FrameFormat;
use sph_scenes::output::particle_frame::{AttributeValues, FieldSelection, ParticleFrame};
use std::path::PathBuf;
use std::process::Command;

fn meshio_available() -> bool {
    let ok = Command::new("python3")
        .args(["-c", "import meshio"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok && std::env::var_os("SPH_REQUIRE_MESHIO").is_some() {
        panic!("SPH_REQUIRE_MESHIO is set but python3 cannot import meshio");
    }
    ok
}

fn frame() -> ParticleFrame {
    let mut f = Fluid::new(0.01, 1000.0);
    let w = f.register_vector_field("micro_rotation").unwrap();
    for i in 0..7 {
        let x = i as sph_core::Real * 0.02;
        f.push(Vec3::new(x, 0.5 - x, 1.0 + x), Vec3::new(-x, 2.0 * x, 0.25));
    }
    for i in 0..7 {
        f.densities[i] = 990.0 + i as sph_core::Real;
        f.vorticity[i] = Vec3::new(0.0, 3.0 * i as sph_core::Real, 4.0);
        f.fields.vector_mut(w)[i] = Vec3::new(1.0, -(i as sph_core::Real), 0.5);
    }
    ParticleFrame::of_fluid(&f, 0.125, &FieldSelection::All)
}

#[test]
fn meshio_reads_our_vtu_and_legacy_frames_with_every_array() {
    if !meshio_available() {
        eprintln!("skipped: python3 cannot import meshio (`pip install meshio`)");
        return;
    }
    let dir = std::env::temp_dir().join(format!("sph-vtk-meshio-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let frame = frame();
    let mut paths = Vec::new();
    for format in [FrameFormat::Vtk, FrameFormat::VtkLegacy] {
        let path = dir.join(format!("frame.{}", format.extension()));
        std::fs::write(&path, format.encode(&frame)).unwrap();
        paths.push(path);
    }
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../.ci/read_vtk_frames.py");
    let out = Command::new("python3").arg(&script).args(&paths).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let read: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for path in &paths {
        let got = &read[path.to_str().unwrap()];
        let what = path.display();
        assert_eq!(got["point_count"], 7, "{what}");
        assert_eq!(got["cells"], serde_json::json!([["vertex", 7]]), "{what}");
        // Compared as the 32-bit values the files hold (the JSON's decimal text reads back
        // to the same f32).
        let points: Vec<f32> = serde_json::from_value(got["points"].clone()).unwrap();
        let expected: Vec<f32> = frame.positions.iter().flatten().copied().collect();
        assert_eq!(points, expected, "{what}: positions");
        let arrays = got["arrays"].as_object().unwrap();
        let names: Vec<&str> = arrays.keys().map(String::as_str).collect();
        assert_eq!(arrays.len(), frame.attributes.len(), "{what}: {names:?}");
        for a in &frame.attributes {
            let array = &arrays[&a.name];
            let shape: Vec<usize> = serde_json::from_value(array["shape"].clone()).unwrap();
            // meshio reads one-component XML arrays as (n, 1), legacy scalars as (n).
            let expected_shape = vec![7, a.components];
            assert!(
                shape == expected_shape || (a.components == 1 && shape == [7]),
                "{what}: {}: shape {shape:?}",
                a.name
            );
            let values: Vec<f32> = serde_json::from_value(array["values"].clone()).unwrap();
            let expected: Vec<f32> = match &a.values {
                AttributeValues::Float(v) => v.clone(),
                AttributeValues::Int(v) => v.iter().map(|&x| x as f32).collect(),
            };
            assert_eq!(values, expected, "{what}: {}", a.name);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
