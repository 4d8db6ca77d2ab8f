//! The `sph` program: `sph scenes`, `sph run`. See `sph --help`.

fn main() -> std::process::ExitCode {
    sph_scenes::cli::main_with_registry(sph_scenes::MethodRegistry::with_builtins())
}
