//! The ±1σ variants of the C export, for robust-control studies: beside the nominal
//! `sysid_<kind>.{h,c}`, the model with its parameters shifted by plus and minus one
//! standard deviation along each principal axis of their covariance
//! ([`Uncertain::principal_axes`]): `sysid_<kind>_pc<k>_plus.{h,c}` and `_minus`, each a
//! complete export under its own prefix, and `sysid_<kind>_variants.h`, which includes
//! them all and says which shift each one is.
//!
//! Principal axes rather than one parameter at a time: fitted parameters are
//! correlated, and moving one by its standard error with the others held lands
//! `1 / sqrt(1 - R_i^2)` joint standard deviations out (`R_i` its multiple correlation
//! with the rest), a set the data rule out. Each axis shift is one joint standard
//! deviation, the shifts are uncorrelated, and together they reproduce the covariance:
//! `sum_k shift_k shift_k^T = C` (half the sum over the `2 k` variants of their outer
//! products).

use super::{c, num, Source};
use crate::model::band::{Axis, Uncertain};
use crate::{Error, Result};

/// The stem of variant `axis` (0-based) on the side `plus`: `sysid_<kind>_pc<k>_plus`.
pub fn stem(s: &Source, axis: usize, plus: bool) -> String {
    format!(
        "{}_pc{}_{}",
        s.stem(),
        axis + 1,
        if plus { "plus" } else { "minus" }
    )
}

/// The principal axes of a source's covariance; fails, saying what to do, when the model
/// file has none or it is not known.
pub fn axes(s: &Source) -> Result<(Uncertain, Vec<Axis>)> {
    let u = Uncertain::of(&[&s.file])?;
    let axes = if s.file.covariance.names.is_empty() {
        vec![]
    } else {
        u.principal_axes()?
    };
    if axes.is_empty() {
        return Err(Error::ModelFile {
            path: s.path.clone().into(),
            message: "no parameter covariance to shift along (the file holds none, or every variance is 0); refit the model with this sysid, or export without --variants".into(),
        });
    }
    Ok((u, axes))
}

/// The variants of one source as `(file name, text)`: two files per variant and the
/// header that includes them.
pub fn render(s: &Source, float: bool) -> Result<Vec<(String, String)>> {
    let (u, axes) = axes(s)?;
    let mut files = vec![];
    let mut includes = String::new();
    let mut comment = format!(
        "/*\n * ±1σ variants of {} (model file {}, v{:04}) for robust-control studies.\n *\n",
        s.stem(),
        c::c_comment(&s.path),
        s.file.version
    );
    for line in WHY.lines() {
        comment += format!(" * {line}").trim_end();
        comment += "\n";
    }
    comment += &one_at_a_time(&u);
    for (k, axis) in axes.iter().enumerate() {
        comment += &format!(
            " *\n * axis {} (eigenvalue {:.4} of the correlation matrix): {} adds the shift, {} subtracts it\n",
            k + 1,
            axis.eigenvalue,
            stem(s, k, true),
            stem(s, k, false)
        );
        for (p, d) in u.params.iter().zip(&axis.shift) {
            let unit = &s.file.parameters[&p.name].unit;
            comment += &format!(
                " *   {}: nominal {} {unit}, shift {}{}\n",
                p.name,
                num(p.value)?,
                if *d >= 0.0 { "+" } else { "" },
                num(*d)?
            );
        }
        for plus in [true, false] {
            let sign = if plus { 1.0 } else { -1.0 };
            let shift: Vec<f64> = axis.shift.iter().map(|d| sign * d).collect();
            let file = u.shifted(&shift).remove(0);
            let path = format!(
                "{}, {}1σ along principal axis {} (see {}_variants.h)",
                s.path,
                if plus { "+" } else { "-" },
                k + 1,
                s.stem()
            );
            let variant = Source::new(path, file)?;
            let name = stem(s, k, plus);
            includes += &format!("#include \"{name}.h\"\n");
            files.extend(c::render_as(&variant, &name, float)?);
        }
    }
    comment += " */\n";
    let up = format!("{}_VARIANTS", s.stem().to_ascii_uppercase());
    files.push((
        format!("{}_variants.h", s.stem()),
        format!(
            "{comment}#ifndef {up}_H\n#define {up}_H\n\n{includes}\n/** the number of variants: two a principal axis */\n#define {up}_COUNT {}\n\n#endif /* {up}_H */\n",
            2 * axes.len()
        ),
    ));
    Ok(files)
}

/// Why the header holds the variants it does.
const WHY: &str =
    "Each variant is the nominal model with every parameter shifted by plus or minus one
standard deviation along one principal axis of the parameters' covariance C: with
C = S R S (S the standard errors, R the correlation matrix) and R = U L U^T, axis k
shifts the parameters by S u_k sqrt(l_k). Why principal axes and not each parameter
alone: the fitted parameters are correlated, and moving one by its standard error
with the others held lands 1 / sqrt(1 - R_i^2) joint standard deviations out (R_i its
multiple correlation with the rest; the figures are below), a set the data rule out.
Each axis shift is one joint standard deviation, the shifts are uncorrelated, and
together they reproduce C: the sum over axes of shift shift^T is C. The axes of R
rather than C do not depend on the units the parameters are written in. Axes with
an eigenvalue below 1e-9 of the largest are left out (combinations the data pin).
Parameters in the model file's units; the values each variant evaluates (SI) are in
its own header.";

/// The joint distance of a one-parameter shift by its standard error,
/// `sqrt((R^-1)_ii) = 1 / sqrt(1 - R_i^2)`, for each parameter that varies.
fn one_at_a_time(u: &Uncertain) -> String {
    let moving: Vec<usize> = (0..u.params.len())
        .filter(|&i| u.covariance[i][i] > 0.0)
        .collect();
    let m = moving.len();
    let sd = |i: usize| u.covariance[i][i].sqrt();
    let r = nalgebra::DMatrix::from_fn(m, m, |a, b| {
        u.covariance[moving[a]][moving[b]] / (sd(moving[a]) * sd(moving[b]))
    });
    let Some(inv) = r.try_inverse() else {
        return " *\n * (R is singular: a one-parameter shift leaves the fitted set entirely)\n"
            .into();
    };
    let list: Vec<String> = moving
        .iter()
        .enumerate()
        .map(|(a, &i)| format!("{} {:.2}", u.params[i].name, inv[(a, a)].max(0.0).sqrt()))
        .collect();
    format!(
        " *\n * one parameter alone shifted by its standard error, in joint standard deviations:\n *   {}\n",
        list.join(", ")
    )
}
