//! Runs that are stopped from outside (issue #13): Ctrl-C (SIGINT) finishes the step, writes
//! the frames due and a checkpoint and exits with 130, and `sph resume` continues the run
//! with every step once in `metrics.csv`; after `kill -9` every file on disk is whole and
//! `metrics.csv` holds only whole rows. Unix only (signals are sent with `kill`).
#![cfg(unix)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sph-interrupt-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// `sph run dam-break` for many steps into `dir`, writing PLY and VTK frames often.
fn start_run(dir: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_sph"))
        .args([
            "run",
            "dam-break",
            "--steps",
            "100000",
            "--fps",
            "400",
            "--format",
            "ply,vtk",
        ])
        .args(["--threads", "1", "--quiet", "--out"])
        .arg(dir)
        .stderr(Stdio::piped())
        .spawn()
        .expect("the sph binary runs")
}

/// Waits until `dir` holds frame `index` (PLY), or panics after a minute.
fn wait_for_frame(dir: &Path, index: usize) {
    let started = Instant::now();
    let file = dir.join(format!("frame_{index:05}.ply"));
    while !file.exists() {
        assert!(started.elapsed() < Duration::from_secs(60), "no {}", file.display());
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn signal(child: &Child, name: &str) {
    let ok = Command::new("kill")
        .args([&format!("-{name}"), &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(ok.success());
}

/// The steps of `metrics.csv`, checking every line is a whole row of the header's width.
fn metric_steps(dir: &Path) -> Vec<u64> {
    let text = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    assert!(text.ends_with('\n'), "a partial last row");
    let mut lines = text.lines();
    let columns = lines.next().unwrap().split(',').count();
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), columns, "a partial row: {l}");
            f[0].parse().unwrap()
        })
        .collect()
}

/// Every PLY frame's size agrees with its header, every VTK file is closed, and the
/// collection lists only files on disk.
fn check_files_whole(dir: &Path) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if name.ends_with(".partial") {
            continue; // A write cut short under its temporary name, never renamed into place.
        }
        let bytes = std::fs::read(&path).unwrap();
        if name.ends_with(".ply") {
            let text = String::from_utf8_lossy(&bytes);
            let end = text.find("end_header\n").expect("a PLY header") + "end_header\n".len();
            let n: usize = text
                .lines()
                .find_map(|l| l.strip_prefix("element vertex "))
                .unwrap()
                .parse()
                .unwrap();
            let properties = text[..end].lines().filter(|l| l.starts_with("property ")).count();
            assert_eq!(bytes.len() - end, n * 4 * properties, "{name}");
        } else if name.ends_with(".vtu") || name.ends_with(".pvd") {
            assert!(bytes.ends_with(b"</VTKFile>\n"), "{name} is cut");
        }
        if name == "fluid.pvd" {
            let text = String::from_utf8(bytes).unwrap();
            for listed in text.split("file=\"").skip(1) {
                let file = &listed[..listed.find('"').unwrap()];
                assert!(dir.join(file).exists(), "fluid.pvd lists {file}, which is not on disk");
            }
        }
    }
}

#[test]
fn ctrl_c_writes_a_checkpoint_exits_130_and_resume_continues() {
    let dir = scratch("sigint");
    let mut child = start_run(&dir);
    wait_for_frame(&dir, 3);
    signal(&child, "INT");
    let status = child.wait().unwrap();
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert_eq!(status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted") && err.contains("sph resume"), "{err}");
    let checkpoint = sph_scenes::checkpoint::latest_checkpoint(&dir)
        .unwrap()
        .expect("a checkpoint");
    let steps = metric_steps(&dir);
    let last = *steps.last().unwrap();
    assert!(
        checkpoint.to_string_lossy().contains(&format!("{last:08}")),
        "{checkpoint:?} vs step {last}"
    );
    check_files_whole(&dir);

    let out = Command::new(env!("CARGO_BIN_EXE_sph"))
        .args(["resume", "--duration", "0.02", "--quiet"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let steps = metric_steps(&dir);
    let expected: Vec<u64> = (0..steps.len() as u64).collect();
    assert_eq!(steps, expected, "every step once, in order");
    assert!(steps.len() as u64 > last + 1, "the resume ran steps");
    check_files_whole(&dir);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn after_kill_9_every_file_is_whole() {
    let dir = scratch("sigkill");
    let mut child = start_run(&dir);
    wait_for_frame(&dir, 4);
    signal(&child, "KILL");
    let _ = child.wait();
    let steps = metric_steps(&dir);
    assert_eq!(steps[0], 0);
    assert!(steps.windows(2).all(|w| w[1] == w[0] + 1), "{steps:?}");
    check_files_whole(&dir);
    let _ = std::fs::remove_dir_all(&dir);
}
