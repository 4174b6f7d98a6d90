//! The words of the card's settings table: a setting's unit from the
//! suffix of its key, what it is, and its value cell (one value, or the
//! distinct values over the cases).

/// The unit of a setting, from the suffix its key carries.
pub(super) fn unit(key: &str) -> &'static str {
    const SUFFIXES: [(&str, &str); 18] = [
        ("_hz_per_s", "Hz/s"),
        ("_kg_m2", "kg m²"),
        ("_kg_m", "kg m"),
        ("_kg", "kg"),
        ("_gpa", "GPa"),
        ("_m_s2", "m/s²"),
        ("_v_per_mm", "V/mm"),
        ("_rad_rms", "rad RMS"),
        ("_um_rms", "µm RMS"),
        ("_mv_rms", "mV RMS"),
        ("_mm", "mm"),
        ("_hz", "Hz"),
        ("_deg", "°"),
        ("_rad", "rad"),
        ("_pct", "%"),
        ("_v", "V"),
        ("_s", "s"),
        (".bits", "bits"),
    ];
    if key == "daq.block_size" {
        return "samples";
    }
    SUFFIXES
        .iter()
        .find(|(s, _)| key.ends_with(s))
        .map_or("", |(_, u)| u)
}

/// What a setting is.
pub(super) fn describe(key: &str) -> &'static str {
    match key {
        "rig.preset" => {
            "preset the rig starts from: `paper` (CoM 10.4 mm beyond the shaft end, as printed) or `paper-inboard`"
        }
        "rig.shaft_diameter_mm" => "shaft diameter",
        "rig.shaft_length_mm" => "overhung shaft length L, support to shaft end",
        "rig.youngs_modulus_gpa" => "Young's modulus of the shaft",
        "rig.poisson_ratio" => "Poisson's ratio",
        "rig.notch_width_mm" => "width of a machined notch (notch model only)",
        "rig.rotor_mass_kg" => "rotor mass",
        "rig.polar_inertia_kg_m2" => "rotor polar moment of inertia",
        "rig.transverse_inertia_kg_m2" => "rotor transverse moment of inertia",
        "rig.com_offset_mm" => "rotor centre of mass beyond the shaft end (negative: inboard)",
        "rig.damping_beta" => "damping factor β of D = β K0 / (2n), on rotating-frame velocities",
        "rig.gravity_m_s2" => "gravity, fixed in the inertial frame along +ξ",
        "probes.radius_mm" => "radius of the probes on the rotor face",
        "probes.angles_deg" => "angles of probes A, B, C from the ξ axis towards η",
        "probes.gap_mm" => "static gap of each probe",
        "probes.sensitivity_v_per_mm" => "sensitivity S: a probe reads −S × gap",
        "probes.linear_range_mm" => "linear range: a gap outside it clips (counted, flagged)",
        "adc.bits" => "ADC resolution (0: no quantisation)",
        "adc.range_v" => "ADC input range",
        "daq.sample_rate_hz" => "samples per second of each probe",
        "daq.block_size" => "samples of each probe per /rig/probes message",
        "noise.tilt_rad_rms" => "probe noise as equivalent tilt resolution",
        "noise.gap_um_rms" => "probe noise as gap, on each probe",
        "noise.voltage_mv_rms" => "probe noise as voltage, on each probe (white Gaussian)",
        "speed.profile" => "speed profile: `ramp`, `constant` or `dwell` steps",
        "start_from" => {
            "`steady`: the run starts in the steady response at its first speed; `rest`: from rest"
        }
        "profile.duration_s" => "length of each run (not a metadata key: from the speed profile)",
        "profile.min_speed_hz" => "lowest shaft speed of the profile (not a metadata key)",
        "profile.max_speed_hz" => "highest shaft speed of the profile (not a metadata key)",
        _ => "",
    }
}

/// Most distinct values of a varying setting the card lists.
const MAX_VALUES: usize = 12;

pub(super) fn values_cell(values: &[String]) -> String {
    let shown: Vec<String> = values
        .iter()
        .take(MAX_VALUES)
        .map(|v| format!("`{v}`"))
        .collect();
    match values.len() {
        1 => shown[0].clone(),
        n if n > MAX_VALUES => format!(
            "varies: {}; … ({n} values; per case in each recording's metadata)",
            shown.join("; ")
        ),
        _ => format!("varies by case: {}", shown.join("; ")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_come_from_key_suffixes() {
        for (key, u) in [
            ("rig.shaft_diameter_mm", "mm"),
            ("rig.polar_inertia_kg_m2", "kg m²"),
            ("rig.rotor_mass_kg", "kg"),
            ("imbalance.mass_eccentricity_kg_m", "kg m"),
            ("rig.youngs_modulus_gpa", "GPa"),
            ("rig.gravity_m_s2", "m/s²"),
            ("probes.sensitivity_v_per_mm", "V/mm"),
            ("noise.tilt_rad_rms", "rad RMS"),
            ("noise.gap_um_rms", "µm RMS"),
            ("adc.range_v", "V"),
            ("adc.bits", "bits"),
            ("daq.block_size", "samples"),
            ("speed.duration_s", "s"),
            ("speed.rate_hz_per_s", "Hz/s"),
            ("rig.poisson_ratio", ""),
            ("rig.preset", ""),
        ] {
            assert_eq!(unit(key), u, "{key}");
        }
    }
}
