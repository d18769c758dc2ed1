//! Check a fits folder the way `scripts/soak.sh` does after many concurrent fits: in each
//! kind's folder every `vNNNN.json` loads with [`ModelFile::load`] and says it is that
//! version, the versions run 1..=M without a gap, and no temporary file (`.tmp-*`) is left.
//!
//!     cargo run --release --example check_fits -- fits
//!
//! Prints one line per kind (`pump 412 versions`) and one `FAIL ...` line per problem;
//! exits 1 when there is any.

use std::path::Path;
use std::process::ExitCode;
use sysid::dataset::Kind;
use sysid::modelfile::{versions, ModelFile};

fn check_kind(dir: &Path, problems: &mut Vec<String>) -> usize {
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with(".tmp-") {
                problems.push(format!(
                    "{}: temporary file left behind",
                    e.path().display()
                ));
            }
        }
    }
    let found = match versions(dir) {
        Ok(v) => v,
        Err(e) => {
            problems.push(e.to_string());
            return 0;
        }
    };
    for (i, (n, path)) in found.iter().enumerate() {
        if *n as usize != i + 1 {
            problems.push(format!(
                "{}: version {n} where {} was expected (a gap or a duplicate)",
                path.display(),
                i + 1
            ));
        }
        match ModelFile::load(path) {
            Ok(m) if m.version == *n => {}
            Ok(m) => problems.push(format!(
                "{}: the file says version {}",
                path.display(),
                m.version
            )),
            Err(e) => problems.push(format!("does not load: {e}")),
        }
    }
    found.len()
}

fn main() -> ExitCode {
    let Some(fits) = std::env::args().nth(1) else {
        eprintln!("usage: check_fits FITS_DIR");
        return ExitCode::from(2);
    };
    let mut problems = vec![];
    for k in Kind::ALL {
        let n = check_kind(&Path::new(&fits).join(k.name()), &mut problems);
        println!("{} {n} versions", k.name());
    }
    for p in &problems {
        println!("FAIL {p}");
    }
    if problems.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}
