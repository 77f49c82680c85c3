//! The contact table: the composed law of every pair of materials, with its parameters
//! resolved and checked (errors name the scenario key).
use super::normal::{hertz::hertz_alpha_for_restitution, linear::linear_damping_ratio};
use super::{effective_shear, effective_youngs, PairLaw};
use crate::config::{
    ContactConfig, MaterialConfig, NormalKind, RollingKind, TangentialKind, TwistingKind,
};
use crate::error::{check_nonneg, check_positive, Error, Result};

/// Resolve the contact table for every pair of materials (`n x n`, symmetric).
pub fn build_table(c: &ContactConfig, mats: &[MaterialConfig]) -> Result<Vec<PairLaw>> {
    check_nonneg("contact.friction", c.friction)?;
    if let Some(k) = c.stiffness {
        check_positive("contact.stiffness", k)?;
    }
    if let Some(d) = c.damping {
        check_nonneg("contact.damping", d)?;
    }
    if let (Some(d), Some(_)) = (c.damping, c.restitution) {
        return Err(Error::invalid(
            "contact.damping",
            d,
            "give either damping or restitution, not both",
        ));
    }
    let check_e = |key: &str, e: f64| -> Result<f64> {
        if !(e.is_finite() && e > 0.0 && e <= 1.0) {
            return Err(Error::invalid(key, e, "restitution must be in (0, 1]"));
        }
        Ok(e)
    };
    if let Some(e) = c.restitution {
        check_e("contact.restitution", e)?;
    }
    if let Some(k) = c.tangential_stiffness {
        check_positive("contact.tangential_stiffness", k)?;
    }
    if let Some(d) = c.tangential_damping {
        check_nonneg("contact.tangential_damping", d)?;
    }
    let linear_like = matches!(c.normal, NormalKind::Linear | NormalKind::Hysteretic);
    if linear_like && c.stiffness.is_none() {
        return Err(Error::invalid(
            "contact.stiffness",
            "missing",
            "the linear and hysteretic laws need a stiffness (N/m)",
        ));
    }
    let need = |key: &str, v: Option<f64>, why: &str| -> Result<f64> {
        match v {
            Some(x) => check_nonneg(&format!("contact.{key}"), x),
            None => Err(Error::invalid(format!("contact.{key}"), "missing", why)),
        }
    };
    // laws with their own dissipation refuse the viscous damping keys
    let no_viscous_damping = |why: &str| -> Result<()> {
        match (c.damping, c.restitution) {
            (Some(d), _) => Err(Error::invalid("contact.damping", d, why)),
            (None, Some(e)) => Err(Error::invalid("contact.restitution", e, why)),
            (None, None) => Ok(()),
        }
    };
    let (mut kk_a, mut k2, mut kc, mut gamma) = (0.0, 0.0, 0.0, 0.0);
    match c.normal {
        NormalKind::KuwabaraKono => {
            kk_a = need(
                "dissipation_constant",
                c.dissipation_constant,
                "kuwabara_kono needs the dissipative constant A (s)",
            )?;
            no_viscous_damping("kuwabara_kono takes its damping from dissipation_constant only")?;
        }
        NormalKind::Hysteretic => {
            k2 = need(
                "unloading_stiffness",
                c.unloading_stiffness,
                "the hysteretic law needs unloading_stiffness k2 (N/m)",
            )?;
            let k1 = c.stiffness.unwrap_or(0.0);
            if k2 < k1 {
                return Err(Error::invalid(
                    "contact.unloading_stiffness",
                    k2,
                    format!("must be at least the loading stiffness {k1} N/m"),
                ));
            }
            kc = check_nonneg(
                "contact.adhesive_stiffness",
                c.adhesive_stiffness.unwrap_or(0.0),
            )?;
            if c.restitution.is_some() {
                return Err(Error::invalid(
                    "contact.restitution",
                    c.restitution.unwrap_or(0.0),
                    "the hysteretic law's restitution is sqrt(k1/k2): set unloading_stiffness",
                ));
            }
        }
        NormalKind::Fractional => {
            let a = need(
                "fractional_order",
                c.fractional_order,
                "the fractional law needs fractional_order alpha in (0, 1]",
            )?;
            if !(a > 0.0 && a <= 1.0) {
                return Err(Error::invalid(
                    "contact.fractional_order",
                    a,
                    "must be in (0, 1]",
                ));
            }
            need(
                "fractional_damping",
                c.fractional_damping,
                "the fractional law needs fractional_damping c_f (N s^alpha m^-3/2)",
            )?;
            no_viscous_damping(
                "the fractional law takes its dissipation from fractional_damping only",
            )?;
            if c.fractional_memory == Some(0) {
                return Err(Error::invalid(
                    "contact.fractional_memory",
                    0,
                    "must be at least 1 step",
                ));
            }
        }
        NormalKind::Jkr => {
            gamma = need(
                "surface_energy",
                c.surface_energy,
                "jkr needs the surface energy gamma (J/m^2); work of adhesion w = 2 gamma",
            )?;
        }
        NormalKind::Dmt => {
            gamma = need(
                "surface_energy",
                c.surface_energy,
                "dmt needs the surface energy gamma (J/m^2)",
            )?;
        }
        _ => {}
    }
    let coh = check_nonneg("contact.cohesion_force", c.cohesion_force.unwrap_or(0.0))?;
    let mu_r = check_nonneg("contact.rolling_friction", c.rolling_friction)?;
    let k_r = match (c.rolling, c.rolling_stiffness) {
        (RollingKind::Spring, None) => {
            return Err(Error::invalid(
                "contact.rolling_stiffness",
                "missing",
                "the spring rolling resistance needs rolling_stiffness k_r (N m/rad)",
            ))
        }
        (_, Some(k)) => check_positive("contact.rolling_stiffness", k)?,
        _ => 0.0,
    };
    let (mut cap_gc, mut cap_v, mut cap_rupt) = (0.0, 0.0, 0.0);
    if let Some(v) = c.bridge_volume {
        cap_v = check_positive("contact.bridge_volume", v)?;
        let g = need(
            "surface_tension",
            c.surface_tension,
            "capillary bridges need surface_tension (N/m)",
        )?;
        let theta_deg = c.contact_angle.unwrap_or(0.0);
        if !(0.0..90.0).contains(&theta_deg) {
            return Err(Error::invalid(
                "contact.contact_angle",
                theta_deg,
                "must be in [0, 90) degrees",
            ));
        }
        let th = theta_deg.to_radians();
        cap_gc = g * th.cos();
        cap_rupt = (1.0 + 0.5 * th) * v.cbrt();
        if matches!(c.normal, NormalKind::Hysteretic | NormalKind::Jkr) {
            return Err(Error::invalid(
                "contact.bridge_volume",
                v,
                "capillary bridges with the hysteretic or JKR law are not supported yet (both keep per-contact state in the same slot)",
            ));
        }
    }
    let (mut ham, mut vdw_smin, mut vdw_cut) = (0.0, 0.0, 0.0);
    if let Some(a) = c.hamaker_constant {
        ham = check_positive("contact.hamaker_constant", a)?;
        vdw_smin = check_positive(
            "contact.vdw_min_separation",
            c.vdw_min_separation.unwrap_or(4e-10),
        )?;
        vdw_cut = need(
            "vdw_cutoff",
            c.vdw_cutoff,
            "van der Waals needs vdw_cutoff (m): the separation beyond which it is cut",
        )?;
        if vdw_cut <= vdw_smin {
            return Err(Error::invalid(
                "contact.vdw_cutoff",
                vdw_cut,
                format!("must exceed vdw_min_separation = {vdw_smin}"),
            ));
        }
    }
    let mu_tw = check_nonneg("contact.twisting_friction", c.twisting_friction)?;
    let k_tw = match (c.twisting, c.twisting_stiffness) {
        (TwistingKind::Spring, None) => {
            return Err(Error::invalid(
                "contact.twisting_stiffness",
                "missing",
                "the spring twisting resistance needs twisting_stiffness k_tw (N m/rad)",
            ))
        }
        (_, Some(k)) => check_positive("contact.twisting_stiffness", k)?,
        _ => 0.0,
    };
    if c.tangential == TangentialKind::LinearHistory
        && c.tangential_stiffness.is_none()
        && !matches!(c.normal, NormalKind::Linear | NormalKind::Hysteretic)
    {
        return Err(Error::invalid(
            "contact.tangential_stiffness",
            "missing",
            "linear_history with a Hertz normal law needs tangential_stiffness (N/m)",
        ));
    }
    let n = mats.len();
    let idx = |name: &str, key: &str| -> Result<usize> {
        mats.iter()
            .position(|m| m.name == name)
            .ok_or_else(|| Error::invalid(key, name, "no material of that name"))
    };
    let mut over_mu = vec![None; n * n];
    let mut over_e = vec![None; n * n];
    for (p, o) in c.pairs.iter().enumerate() {
        let a = idx(&o.materials[0], &format!("contact.pairs[{p}].materials"))?;
        let b = idx(&o.materials[1], &format!("contact.pairs[{p}].materials"))?;
        if let Some(mu) = o.friction {
            check_nonneg(&format!("contact.pairs[{p}].friction"), mu)?;
            over_mu[a * n + b] = Some(mu);
            over_mu[b * n + a] = Some(mu);
        }
        if let Some(e) = o.restitution {
            check_e(&format!("contact.pairs[{p}].restitution"), e)?;
            if matches!(
                c.normal,
                NormalKind::KuwabaraKono | NormalKind::Hysteretic | NormalKind::Fractional
            ) {
                return Err(Error::invalid(
                    format!("contact.pairs[{p}].restitution"),
                    e,
                    "this normal law takes its dissipation from its own parameters, not a restitution",
                ));
            }
            over_e[a * n + b] = Some(e);
            over_e[b * n + a] = Some(e);
        }
    }
    let mut table = Vec::with_capacity(n * n);
    for a in 0..n {
        for b in 0..n {
            let (ma, mb) = (&mats[a], &mats[b]);
            let estar = effective_youngs(ma, mb);
            let gstar = effective_shear(ma, mb);
            let e = over_e[a * n + b].or(c.restitution);
            let (kn, cn_abs, cn_rel) = match c.normal {
                NormalKind::Linear => {
                    let k = c.stiffness.unwrap();
                    match e {
                        Some(e) => (k, 0.0, linear_damping_ratio(e)),
                        None => (k, c.damping.unwrap_or(0.0), 0.0),
                    }
                }
                NormalKind::Hertz | NormalKind::Dmt | NormalKind::Jkr => {
                    let k = c.stiffness.unwrap_or(4.0 / 3.0 * estar);
                    match e {
                        Some(e) => (k, 0.0, hertz_alpha_for_restitution(e)),
                        None => (k, c.damping.unwrap_or(0.0), 0.0),
                    }
                }
                NormalKind::KuwabaraKono | NormalKind::Fractional => {
                    (c.stiffness.unwrap_or(4.0 / 3.0 * estar), 0.0, 0.0)
                }
                NormalKind::Hysteretic => (c.stiffness.unwrap(), c.damping.unwrap_or(0.0), 0.0),
            };
            let (kt, ct) = match c.tangential {
                TangentialKind::None => (0.0, 0.0),
                TangentialKind::Kinetic => {
                    let ct = c.tangential_damping.ok_or_else(|| {
                        Error::invalid(
                            "contact.tangential_damping",
                            "missing",
                            "kinetic friction needs tangential_damping c_t (kg/s): F_t = -min(c_t |v_t|, mu F_n)",
                        )
                    })?;
                    (0.0, ct)
                }
                TangentialKind::LinearHistory => (
                    c.tangential_stiffness.unwrap_or(2.0 / 7.0 * kn),
                    c.tangential_damping.unwrap_or(0.0),
                ),
                TangentialKind::Mindlin => (
                    c.tangential_stiffness.unwrap_or(8.0 * gstar),
                    c.tangential_damping.unwrap_or(0.0),
                ),
            };
            table.push(PairLaw {
                normal: c.normal,
                kn,
                cn_abs,
                cn_rel,
                tangential: c.tangential,
                kt,
                ct,
                mu: over_mu[a * n + b].unwrap_or(c.friction),
                kk: 1.5 * kk_a * kn,
                k2,
                kc,
                adh: 4.0 * std::f64::consts::PI * gamma,
                coh,
                rolling: c.rolling,
                mu_r,
                k_r,
                twisting: c.twisting,
                mu_tw,
                k_tw,
                cap_gc,
                cap_v,
                cap_rupt,
                ham,
                vdw_smin,
                vdw_cut,
                jkr_w: if c.normal == NormalKind::Jkr {
                    2.0 * gamma
                } else {
                    0.0
                },
                frac_c: c.fractional_damping.unwrap_or(0.0),
            });
        }
    }
    Ok(table)
}
