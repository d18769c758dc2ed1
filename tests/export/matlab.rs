//! The MATLAB export, run with Octave when it is installed.

use super::{actuator_grid, models, pump_grid, transient_reference, which, worst, SEQUENCES};
use std::process::Command;
use sysid::export::{self, Evaluator, Format, Options, Source};
use sysid::model::pump::PumpModel;

/// Octave script lines printing what [`case`] compares, through the MATLAB handles.
fn octave_script(s: &Source) -> (String, Vec<f64>) {
    let mut o = format!("m = {}();\n", s.stem());
    let mut want = vec![];
    let pr = "printf('%.17g\\n', y(:));\n";
    match &s.model {
        Evaluator::Pump(m) => {
            // the stagewise knee search is a slow loop in Octave: a coarser grid
            let step = if matches!(m, PumpModel::Stagewise(_)) {
                7
            } else {
                1
            };
            let g: Vec<_> = pump_grid().into_iter().step_by(step).collect();
            let list = |f: fn(&(f64, f64, f64)) -> f64| {
                g.iter()
                    .map(|x| format!("{:e}", f(x)))
                    .collect::<Vec<_>>()
                    .join(" ")
            };
            o += &format!(
                "d = [{}]; dd = [{}]; p = [{}];\n",
                list(|x| x.0),
                list(|x| x.1),
                list(|x| x.2)
            );
            o += &format!("y = m.force(d, dd, p); {pr}y = m.dforce_dd(d, dd, p); {pr}");
            want.extend(g.iter().map(|&(d, dd, p)| m.force(d, dd, p)));
            want.extend(g.iter().map(|&(d, dd, p)| m.dforce_dd(d, dd, p)));
        }
        Evaluator::Actuator(a) => {
            let g = actuator_grid();
            let d: Vec<_> = g.iter().map(|x| format!("{:e}", x.0)).collect();
            let p: Vec<_> = g.iter().map(|x| format!("{:e}", x.1)).collect();
            o += &format!("d = [{}]; p = [{}];\n", d.join(" "), p.join(" "));
            o += &format!("y = m.force_static(d, p); {pr}y = m.dforce_dd(d, p); {pr}");
            want.extend(g.iter().map(|&(d, p)| a.force_static_at(d, p)));
            want.extend(g.iter().map(|&(d, p)| a.dforce_dd_at(d, p)));
        }
        Evaluator::Transient(m) => {
            for (p, dt, on, off, n) in SEQUENCES.into_iter().take(5) {
                o += &format!("s = m.init({p:e}, {dt:e}); y = zeros({n}, 1);\nfor k = 0:{}\n  [y(k + 1), s] = m.step(s, k >= {on} && k < {});\nend\n{pr}", n - 1, off.min(n));
                want.extend(transient_reference(m, p, dt, on, off, n));
                o += &format!(
                    "t = (0:{n}) * {dt:e}; y = m.response(t, {:e}, {p:e}); {pr}",
                    on as f64 * dt
                );
                let t: Vec<f64> = (0..=n).map(|k| k as f64 * dt).collect();
                want.extend(m.response(&t, on as f64 * dt, p));
            }
        }
    }
    (o, want)
}

#[test]
fn the_matlab_export_evaluates_what_the_library_does_in_octave() {
    let dir = tempfile::tempdir().unwrap();
    let sources = models();
    // the files are written whatever happens next
    let folder = |i: usize, s: &Source| dir.path().join(format!("{}-{i}", s.stem()));
    for (i, s) in sources.iter().enumerate() {
        let out = folder(i, s);
        let f = export::export(
            std::slice::from_ref(s),
            &out,
            Options {
                format: Format::Matlab,
                float: false,
            },
        )
        .unwrap();
        let text = std::fs::read_to_string(&f[0]).unwrap();
        assert!(
            text.starts_with(&format!("function m = {}()", s.stem()))
                && text.contains(&"ab".repeat(32))
        );
    }
    if !which("octave-cli") {
        println!("skipped running the MATLAB export: no octave-cli on this machine");
        return;
    }
    let results: Vec<(String, f64, usize)> = std::thread::scope(|scope| {
        let hs: Vec<_> = sources
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let out = folder(i, s);
                scope.spawn(move || {
                    let (script, want) = octave_script(s);
                    std::fs::write(out.join("check.m"), script).unwrap();
                    let o = Command::new("octave-cli")
                        .current_dir(&out)
                        .args(["--no-gui", "--norc", "--quiet", "check.m"])
                        .output()
                        .unwrap();
                    let text = String::from_utf8_lossy(&o.stdout);
                    let got: Vec<f64> =
                        text.lines().filter_map(|l| l.trim().parse().ok()).collect();
                    assert_eq!(
                        got.len(),
                        want.len(),
                        "{}: octave printed {} values\n{}",
                        s.path,
                        got.len(),
                        String::from_utf8_lossy(&o.stderr)
                    );
                    let (e, n, _) = worst(&got, &want, &vec![true; want.len()], false);
                    (format!("{} {}", s.stem(), s.file.model), e, n)
                })
            })
            .collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (name, e, n) in results {
        println!("octave {name}: max rel {e:.2e} over {n} values");
        assert!(e < 1e-8, "{name}: {e}");
    }
}
