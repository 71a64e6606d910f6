//! The lumped models of the paper's section 2 ("Heart and valves", "Vascular beds") as
//! parameter types: four chambers with two-Hill free-wall elastances (`eq:Efw`), septal
//! interaction, pericardium, AV-plane piston and source resistance (`eq:chambers_P`,
//! `eq:pn_coupling`); Mynard valves (`eq:Bernoulli`, `eq:dxi`); the generic vascular bed.
//! The couplings that run them at segment ends are in [`crate::coupling`]. SI units:
//! elastance Pa/m³, volume m³, resistance Pa·s/m³, compliance m³/Pa.

pub mod elastance;
pub mod valve;

pub use elastance::{ActivationShape, FreeWallElastance};
pub use valve::{ValveSpec, ValveState};

/// The four chambers, in the order the heart's arrays use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Chamber {
    LeftAtrium = 0,
    LeftVentricle = 1,
    RightAtrium = 2,
    RightVentricle = 3,
}

impl Chamber {
    pub const ALL: [Chamber; 4] =
        [Chamber::LeftAtrium, Chamber::LeftVentricle, Chamber::RightAtrium, Chamber::RightVentricle];

    /// The chamber across the septum.
    pub fn contralateral(self) -> Chamber {
        match self {
            Chamber::LeftAtrium => Chamber::RightAtrium,
            Chamber::RightAtrium => Chamber::LeftAtrium,
            Chamber::LeftVentricle => Chamber::RightVentricle,
            Chamber::RightVentricle => Chamber::LeftVentricle,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Chamber::LeftAtrium => "left atrium",
            Chamber::LeftVentricle => "left ventricle",
            Chamber::RightAtrium => "right atrium",
            Chamber::RightVentricle => "right ventricle",
        }
    }

    pub fn is_ventricle(self) -> bool {
        matches!(self, Chamber::LeftVentricle | Chamber::RightVentricle)
    }
}

/// One chamber's constants (`eq:chambers_P`, `eq:pn_coupling`, `eq:Efw`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChamberSpec {
    /// Ē_fw^max, scaled beat by beat.
    pub max_elastance_pa_m3: f64,
    pub min_elastance_pa_m3: f64,
    /// V_{p=0}.
    pub unstressed_volume_m3: f64,
    /// K_s of the source resistance: p = … E_nat (V − V0)(1 − K_s q).
    pub source_resistance_s_m3: f64,
    pub initial_volume_m3: f64,
    pub shape: ActivationShape,
}

/// The pericardium: p_pc = k exp((V_pc − V_pc,0)/φ), V_pc = Σ chamber volumes + myocardium +
/// pericardial fluid (Mynard & Smolich 2015; values in docs/model.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PericardiumSpec {
    pub stiffness_pa: f64,
    pub reference_volume_m3: f64,
    pub volume_scale_m3: f64,
    pub fluid_volume_m3: f64,
    pub myocardial_volume_m3: f64,
}

impl PericardiumSpec {
    pub fn pressure(&self, chamber_volume_m3: f64) -> f64 {
        let volume = chamber_volume_m3 + self.fluid_volume_m3 + self.myocardial_volume_m3;
        self.stiffness_pa * ((volume - self.reference_volume_m3) / self.volume_scale_m3).exp()
    }
}

/// One beat: its duration and, per chamber, the factor on Ē_max and on τ1, τ2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeatSpec {
    pub duration_s: f64,
    pub elastance_scale: [f64; 4],
    pub tau_scale: [f64; 4],
}

impl BeatSpec {
    /// A beat of the given duration with the baseline E_max and τ.
    pub fn regular(duration_s: f64) -> Self {
        BeatSpec { duration_s, elastance_scale: [1.0; 4], tau_scale: [1.0; 4] }
    }
}

/// The whole heart: chambers, septa, pericardium, AV-plane piston, mitral and tricuspid valves
/// and the beat sequence.
#[derive(Clone, Debug, PartialEq)]
pub struct HeartSpec {
    pub chambers: [ChamberSpec; 4],
    pub ventricular_septum_elastance_pa_m3: f64,
    pub atrial_septum_elastance_pa_m3: f64,
    /// μ_AV in E_nat = E_fw E_sep/(E_fw + E_sep) − μ_AV q (the paper's form), Pa·s/m⁶.
    pub av_piston_pa_s_m6: f64,
    pub pericardium: PericardiumSpec,
    pub mitral: ValveSpec,
    pub tricuspid: ValveSpec,
    /// Ventricular onset of the first beat.
    pub first_onset_s: f64,
    pub beats: Vec<BeatSpec>,
}

impl HeartSpec {
    /// The ventricular onsets (R-waves) of every beat.
    pub fn onsets(&self) -> Vec<f64> {
        let mut t = self.first_onset_s;
        self.beats
            .iter()
            .map(|b| {
                let onset = t;
                t += b.duration_s;
                onset
            })
            .collect()
    }

    /// The free-wall elastance of a chamber over all beats.
    pub fn elastance(&self, chamber: Chamber) -> FreeWallElastance {
        let spec = &self.chambers[chamber as usize];
        let beats: Vec<(f64, f64, f64, f64)> = self
            .onsets()
            .into_iter()
            .zip(&self.beats)
            .map(|(onset, beat)| {
                let k = chamber as usize;
                (onset, beat.duration_s, spec.max_elastance_pa_m3 * beat.elastance_scale[k], beat.tau_scale[k])
            })
            .collect();
        FreeWallElastance::new(spec.shape, spec.min_elastance_pa_m3, &beats)
    }

    /// Everything wrong with the heart's constants.
    pub fn problems(&self) -> Vec<String> {
        let mut problems = Vec::new();
        let positive = |v: f64| v.is_finite() && v > 0.0;
        for chamber in Chamber::ALL {
            let c = &self.chambers[chamber as usize];
            let name = chamber.name();
            if !positive(c.min_elastance_pa_m3)
                || !(c.max_elastance_pa_m3.is_finite() && c.max_elastance_pa_m3 >= c.min_elastance_pa_m3)
            {
                problems.push(format!(
                    "{name}: need 0 < E_min ≤ E_max, got {} and {} Pa/m³",
                    c.min_elastance_pa_m3, c.max_elastance_pa_m3
                ));
            }
            if !(c.unstressed_volume_m3.is_finite() && c.unstressed_volume_m3 >= 0.0) {
                problems.push(format!(
                    "{name}: the unstressed volume must be non-negative, got {} m³",
                    c.unstressed_volume_m3
                ));
            }
            if !(c.source_resistance_s_m3.is_finite() && c.source_resistance_s_m3 >= 0.0) {
                problems.push(format!(
                    "{name}: the source resistance must be non-negative, got {}",
                    c.source_resistance_s_m3
                ));
            }
            if !positive(c.initial_volume_m3) {
                problems.push(format!("{name}: the initial volume must be positive, got {} m³", c.initial_volume_m3));
            }
            let s = &c.shape;
            if !(positive(s.m1)
                && positive(s.m2)
                && positive(s.tau1_fraction)
                && positive(s.tau2_fraction)
                && s.onset_fraction.is_finite())
            {
                problems.push(format!("{name}: the activation shape must have positive m1, m2, τ1, τ2"));
            }
        }
        if !positive(self.ventricular_septum_elastance_pa_m3) || !positive(self.atrial_septum_elastance_pa_m3) {
            problems.push("the septal elastances must be positive".to_string());
        }
        if !(self.av_piston_pa_s_m6.is_finite() && self.av_piston_pa_s_m6 >= 0.0) {
            problems.push(format!("the AV-plane piston constant must be non-negative, got {}", self.av_piston_pa_s_m6));
        }
        let p = &self.pericardium;
        if !(positive(p.stiffness_pa)
            && positive(p.volume_scale_m3)
            && p.reference_volume_m3.is_finite()
            && p.fluid_volume_m3 >= 0.0
            && p.myocardial_volume_m3 >= 0.0)
        {
            problems
                .push("the pericardium needs positive stiffness and volume scale, non-negative volumes".to_string());
        }
        for (name, valve) in [("mitral valve", &self.mitral), ("tricuspid valve", &self.tricuspid)] {
            problems.extend(valve.problems().into_iter().map(|m| format!("{name}: {m}")));
        }
        if self.beats.is_empty() {
            problems.push("the heart needs at least one beat".to_string());
        }
        for (i, beat) in self.beats.iter().enumerate() {
            if !positive(beat.duration_s) || beat.elastance_scale.iter().chain(&beat.tau_scale).any(|&v| !positive(v)) {
                problems.push(format!("beat {}: duration and scales must be positive", i + 1));
            }
        }
        if !self.first_onset_s.is_finite() {
            problems.push("the first onset must be finite".to_string());
        }
        problems
    }
}

/// One arterial inlet of a generic vascular bed: Z_art into C_art, then R_vb (pressure-dependent,
/// with zero-flow pressure) into the bed's venous compartment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BedInletSpec {
    pub impedance_pa_s_m3: f64,
    pub compliance_m3_pa: f64,
    /// R0 of R_vb = R0 (p_tm0 − P_zf)/(p_tm − P_zf).
    pub resistance_pa_s_m3: f64,
    pub initial_pressure_pa: f64,
}

/// The generic vascular bed of the paper's Fig. 3a, with any number of arterial inlets sharing
/// one venous compartment (C_ven, Z_ven) that drains into one vein.
#[derive(Clone, Debug, PartialEq)]
pub struct GenericBedSpec {
    pub inlets: Vec<BedInletSpec>,
    pub venous_compliance_m3_pa: f64,
    pub venous_impedance_pa_s_m3: f64,
    pub venous_initial_pressure_pa: f64,
    /// P_zf: below this transmural pressure the bed carries no flow.
    pub zero_flow_pressure_pa: f64,
    /// p_tm0, the transmural pressure at which R_vb = R0.
    pub reference_transmural_pressure_pa: f64,
    /// p_ext of p_tm = p − p_ext.
    pub external_pressure_pa: f64,
}

impl GenericBedSpec {
    pub fn problems(&self) -> Vec<String> {
        let mut problems = Vec::new();
        let positive = |v: f64| v.is_finite() && v > 0.0;
        for (i, inlet) in self.inlets.iter().enumerate() {
            if !(inlet.impedance_pa_s_m3.is_finite() && inlet.impedance_pa_s_m3 >= 0.0)
                || !positive(inlet.compliance_m3_pa)
                || !positive(inlet.resistance_pa_s_m3)
                || !inlet.initial_pressure_pa.is_finite()
            {
                problems.push(format!("inlet {}: needs Z ≥ 0, C > 0, R0 > 0 and a finite initial pressure", i + 1));
            }
        }
        if !positive(self.venous_compliance_m3_pa)
            || !(self.venous_impedance_pa_s_m3.is_finite() && self.venous_impedance_pa_s_m3 >= 0.0)
        {
            problems.push("the venous side needs C > 0 and Z ≥ 0".to_string());
        }
        if !(self.reference_transmural_pressure_pa > self.zero_flow_pressure_pa)
            || !self.external_pressure_pa.is_finite()
        {
            problems.push("the reference transmural pressure must exceed the zero-flow pressure".to_string());
        }
        problems
    }

    /// q_cap through R_vb from an arterial pressure to the venous pressure.
    pub fn capillary_flow(&self, inlet: &BedInletSpec, arterial_pa: f64, venous_pa: f64) -> f64 {
        let law = PressureDependentResistance {
            reference_resistance_pa_s_m3: inlet.resistance_pa_s_m3,
            zero_flow_pressure_pa: self.zero_flow_pressure_pa,
            reference_transmural_pressure_pa: self.reference_transmural_pressure_pa,
            external_pressure_pa: self.external_pressure_pa,
        };
        law.flow(arterial_pa, venous_pa)
    }
}

/// The paper's R_vb = R0 (p_tm0 − P_zf)/(p_tm − P_zf) for p_tm > P_zf, ∞ below, with
/// p_tm = p_upstream − p_ext: the flow law of every bed resistance (capillaries, liver).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PressureDependentResistance {
    pub reference_resistance_pa_s_m3: f64,
    pub zero_flow_pressure_pa: f64,
    pub reference_transmural_pressure_pa: f64,
    pub external_pressure_pa: f64,
}

impl PressureDependentResistance {
    /// The flow from `upstream_pa` to `downstream_pa`.
    pub fn flow(&self, upstream_pa: f64, downstream_pa: f64) -> f64 {
        let transmural = upstream_pa - self.external_pressure_pa;
        if transmural <= self.zero_flow_pressure_pa {
            return 0.0;
        }
        let conductance = (transmural - self.zero_flow_pressure_pa)
            / (self.reference_resistance_pa_s_m3
                * (self.reference_transmural_pressure_pa - self.zero_flow_pressure_pa));
        (upstream_pa - downstream_pa) * conductance
    }
}

/// The hepatic bed of the paper's Fig. 3b: arterial inlets (the hepatic artery and the
/// splanchnic beds — spleen, stomach, intestines — whose venous blood reaches the liver through
/// the portal vein) each through Z_art into C_art and then R_vb into one common portal/arterial
/// compartment C_p/a; the liver's resistance (pressure-dependent like R_vb) leads to the venous
/// compartment, which drains through Z_ven into the hepatic vein.
#[derive(Clone, Debug, PartialEq)]
pub struct HepaticBedSpec {
    pub inlets: Vec<BedInletSpec>,
    pub portal_compliance_m3_pa: f64,
    pub portal_initial_pressure_pa: f64,
    /// The liver: R0 with the same pressure dependence as R_vb, on the portal pressure.
    pub liver_resistance_pa_s_m3: f64,
    pub venous_compliance_m3_pa: f64,
    pub venous_impedance_pa_s_m3: f64,
    pub venous_initial_pressure_pa: f64,
    pub zero_flow_pressure_pa: f64,
    pub reference_transmural_pressure_pa: f64,
    pub portal_reference_transmural_pressure_pa: f64,
    pub external_pressure_pa: f64,
}

impl HepaticBedSpec {
    pub fn problems(&self) -> Vec<String> {
        let mut problems = self.arterial_side().problems();
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !positive(self.portal_compliance_m3_pa)
            || !positive(self.liver_resistance_pa_s_m3)
            || !self.portal_initial_pressure_pa.is_finite()
        {
            problems.push("the portal compartment needs C > 0, R_liver > 0 and a finite initial pressure".into());
        }
        if !(self.portal_reference_transmural_pressure_pa > self.zero_flow_pressure_pa) {
            problems.push("the portal reference transmural pressure must exceed the zero-flow pressure".into());
        }
        problems
    }

    /// The arterial side seen as a generic bed (its inlets drain through R_vb into the portal
    /// compartment), for validation.
    fn arterial_side(&self) -> GenericBedSpec {
        GenericBedSpec {
            inlets: self.inlets.clone(),
            venous_compliance_m3_pa: self.venous_compliance_m3_pa,
            venous_impedance_pa_s_m3: self.venous_impedance_pa_s_m3,
            venous_initial_pressure_pa: self.venous_initial_pressure_pa,
            zero_flow_pressure_pa: self.zero_flow_pressure_pa,
            reference_transmural_pressure_pa: self.reference_transmural_pressure_pa,
            external_pressure_pa: self.external_pressure_pa,
        }
    }

    /// R_vb of one arterial inlet into the portal compartment.
    pub fn inlet_resistance(&self, inlet: &BedInletSpec) -> PressureDependentResistance {
        PressureDependentResistance {
            reference_resistance_pa_s_m3: inlet.resistance_pa_s_m3,
            zero_flow_pressure_pa: self.zero_flow_pressure_pa,
            reference_transmural_pressure_pa: self.reference_transmural_pressure_pa,
            external_pressure_pa: self.external_pressure_pa,
        }
    }

    /// Flow through the liver from the portal to the venous compartment.
    pub fn liver_flow(&self, portal_pa: f64, venous_pa: f64) -> f64 {
        let liver = PressureDependentResistance {
            reference_resistance_pa_s_m3: self.liver_resistance_pa_s_m3,
            zero_flow_pressure_pa: self.zero_flow_pressure_pa,
            reference_transmural_pressure_pa: self.portal_reference_transmural_pressure_pa,
            external_pressure_pa: self.external_pressure_pa,
        };
        liver.flow(portal_pa, venous_pa)
    }
}

/// One myocardial layer of a coronary bed (`eq:coronary_R12m`, `eq:coronary_Vi`): R1 into the
/// compartment of volume V1, Rm into V2, R2 out; R_i = R0_i (V0_i/V_i)², R_m = R0_m ((V0_1/V1)² +
/// (V0_2/V2)²); each compartment's pressure is p = p_im + (V − V0)/C, with the intramyocardial
/// pressure p_im = cavity_fraction · p_ventricle + contraction_volume · E_fw,ventricle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoronaryLayerSpec {
    pub r1_pa_s_m3: f64,
    pub rm_pa_s_m3: f64,
    pub r2_pa_s_m3: f64,
    pub c1_m3_pa: f64,
    pub c2_m3_pa: f64,
    pub v01_m3: f64,
    pub v02_m3: f64,
    pub cavity_fraction: f64,
    pub contraction_volume_m3: f64,
}

/// A coronary bed: the epicardial artery's terminal feeds, through Z_art, an arterial
/// compartment; from it three layers (subendocardial, midwall, subepicardial) in parallel drain
/// into a venous compartment and through Z_ven into a coronary vein. The intramyocardial
/// pressure comes from `ventricle` (left for LAD and LCx, right for the RCA).
#[derive(Clone, Debug, PartialEq)]
pub struct CoronaryBedSpec {
    pub arterial_impedance_pa_s_m3: f64,
    pub arterial_compliance_m3_pa: f64,
    pub arterial_initial_pressure_pa: f64,
    pub layers: [CoronaryLayerSpec; 3],
    pub venous_compliance_m3_pa: f64,
    pub venous_impedance_pa_s_m3: f64,
    pub venous_initial_pressure_pa: f64,
    pub ventricle: Chamber,
}

impl CoronaryBedSpec {
    pub fn problems(&self) -> Vec<String> {
        let mut problems = Vec::new();
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !(self.arterial_impedance_pa_s_m3 >= 0.0) || !positive(self.arterial_compliance_m3_pa) {
            problems.push("the arterial side needs Z ≥ 0 and C > 0".into());
        }
        if !(self.venous_impedance_pa_s_m3 >= 0.0) || !positive(self.venous_compliance_m3_pa) {
            problems.push("the venous side needs Z ≥ 0 and C > 0".into());
        }
        if !self.ventricle.is_ventricle() {
            problems.push("the intramyocardial pressure must come from a ventricle".into());
        }
        for (i, layer) in self.layers.iter().enumerate() {
            let ok = [
                layer.r1_pa_s_m3,
                layer.rm_pa_s_m3,
                layer.r2_pa_s_m3,
                layer.c1_m3_pa,
                layer.c2_m3_pa,
                layer.v01_m3,
                layer.v02_m3,
            ]
            .iter()
            .all(|&v| positive(v))
                && layer.cavity_fraction.is_finite()
                && layer.contraction_volume_m3.is_finite();
            if !ok {
                problems.push(format!("layer {}: resistances, compliances and volumes must be positive", i + 1));
            }
        }
        if ![self.arterial_initial_pressure_pa, self.venous_initial_pressure_pa].iter().all(|p| p.is_finite()) {
            problems.push("initial pressures must be finite".into());
        }
        problems
    }
}
