//! The lumped finite-element chain: element split, lumped mass and stiffness (docs/model.md 1).
//!
//! Nodes 0..n, node 0 the table / hook, node n the bit. The free degrees of freedom
//! are nodes 1..n, stored at indices 0..n-1; element e (index 0..n-1) joins node e to
//! node e+1, so element 0 ties the first free node to the table.

use crate::model::Model;

/// One field (axial or torsional) of the lumped chain.
#[derive(Clone, Debug, PartialEq)]
pub struct Chain {
    /// Lumped mass (kg) or inertia (kg m2) of each free node, the bit's extra last.
    pub mass: Vec<f64>,
    /// Stiffness of each element, N/m (axial, E A / Le) or N m/rad (torsional, G Jp / Le).
    pub stiffness: Vec<f64>,
}

impl Chain {
    /// Number of free degrees of freedom (= elements).
    pub fn len(&self) -> usize {
        self.mass.len()
    }

    /// Whether the chain has no element (never, for a validated model).
    pub fn is_empty(&self) -> bool {
        self.mass.is_empty()
    }

    /// Diagonal of the assembled stiffness K: K_ii = k_i + k_{i+1}, the bit row k_{n-1}
    /// alone (a free end).
    pub fn stiffness_diagonal(&self) -> Vec<f64> {
        let k = &self.stiffness;
        (0..k.len()).map(|i| k[i] + k.get(i + 1).copied().unwrap_or(0.0)).collect()
    }

    /// Upper off-diagonal of K: K_{i,i+1} = -k_{i+1}, length n - 1.
    pub fn stiffness_off_diagonal(&self) -> Vec<f64> {
        self.stiffness[1..].iter().map(|k| -k).collect()
    }

    /// The chain with node 0 made a degree of freedom of mass `mass`, tied to the frame by
    /// an element of stiffness `stiffness` (0: free): a PI drive's torsion, a free top's
    /// axial field.
    pub fn with_top(&self, mass: f64, stiffness: f64) -> Chain {
        let mut c =
            Chain { mass: Vec::with_capacity(self.len() + 1), stiffness: Vec::with_capacity(self.len() + 1) };
        c.mass.push(mass);
        c.mass.extend_from_slice(&self.mass);
        c.stiffness.push(stiffness);
        c.stiffness.extend_from_slice(&self.stiffness);
        c
    }

    /// Series stiffness of the whole chain, 1 / sum_e 1/k_e.
    pub fn series_stiffness(&self) -> f64 {
        1.0 / self.stiffness.iter().map(|k| 1.0 / k).sum::<f64>()
    }
}

/// The discretised string: both fields and what the loads need of the geometry.
#[derive(Clone, Debug, PartialEq)]
pub struct Discretisation {
    /// Axial field: masses (kg) and element stiffnesses E A / Le (N/m).
    pub axial: Chain,
    /// Torsional field: inertias (kg m2) and element stiffnesses G Jp / Le (N m/rad).
    pub torsion: Chain,
    /// Number of elements given to each section.
    pub elements_per_section: Vec<usize>,
    /// Mass of the string without the bit, kg (for the wall friction, eq 13).
    pub string_mass_kg: f64,
    /// The half of the top element's inertia that node 0 carries, kg m2 (the table
    /// turns it at a fixed speed; a PI top drive adds it to its own inertia).
    pub top_inertia_kg_m2: f64,
    /// The half of the top element's mass that node 0 carries, kg (a free top moves it).
    pub top_mass_kg: f64,
}

/// Shares `elements` between sections in proportion to their length: largest-remainder
/// rounding with at least one element per section. Ties go to the upper section.
///
/// Panics if `elements < lengths.len()` (validation refuses that case first).
pub fn split_elements(lengths: &[f64], elements: usize) -> Vec<usize> {
    assert!(elements >= lengths.len(), "fewer elements than sections");
    let total: f64 = lengths.iter().sum();
    let quotas: Vec<f64> = lengths.iter().map(|l| elements as f64 * l / total).collect();
    let mut counts: Vec<usize> = quotas.iter().map(|q| (q.floor() as usize).max(1)).collect();
    let mut assigned: usize = counts.iter().sum();
    // Order sections by how much they are owed (quota - count), most first.
    let owed = |counts: &[usize], i: usize| quotas[i] - counts[i] as f64;
    while assigned < elements {
        let i = (0..counts.len())
            .max_by(|&a, &b| owed(&counts, a).total_cmp(&owed(&counts, b)).then(b.cmp(&a)))
            .expect("at least one section");
        counts[i] += 1;
        assigned += 1;
    }
    while assigned > elements {
        // Forcing one element per section over-assigned: take from the most over-served.
        let i = (0..counts.len())
            .filter(|&i| counts[i] > 1)
            .min_by(|&a, &b| owed(&counts, a).total_cmp(&owed(&counts, b)).then(b.cmp(&a)))
            .expect("a section with more than one element");
        counts[i] -= 1;
        assigned -= 1;
    }
    counts
}

/// Builds the lumped chain of `model` with `elements` elements in total (eqs 2, 4, 8, 9).
pub fn discretise(model: &Model, elements: usize) -> Discretisation {
    let lengths: Vec<f64> = model.sections.iter().map(|s| s.length_m).collect();
    let per_section = split_elements(&lengths, elements);
    let n = elements;
    let mut axial = Chain { mass: vec![0.0; n], stiffness: Vec::with_capacity(n) };
    let mut torsion = Chain { mass: vec![0.0; n], stiffness: Vec::with_capacity(n) };
    let mut e = 0;
    let (mut top_mass_kg, mut top_inertia_kg_m2) = (0.0, 0.0);
    for (section, &count) in model.sections.iter().zip(&per_section) {
        let le = section.length_m / count as f64;
        let (area, jp) = (section.area_m2(), section.polar_moment_m4());
        let (half_mass, half_inertia) =
            (section.density_kg_m3 * area * le / 2.0, section.density_kg_m3 * jp * le / 2.0);
        for _ in 0..count {
            axial.stiffness.push(section.youngs_modulus_pa * area / le);
            torsion.stiffness.push(section.shear_modulus_pa * jp / le);
            // Element e joins node e (free index e - 1, or the table) to node e + 1.
            if e > 0 {
                axial.mass[e - 1] += half_mass;
                torsion.mass[e - 1] += half_inertia;
            } else {
                (top_mass_kg, top_inertia_kg_m2) = (half_mass, half_inertia);
            }
            axial.mass[e] += half_mass;
            torsion.mass[e] += half_inertia;
            e += 1;
        }
    }
    axial.mass[n - 1] += model.bit.mass_kg;
    torsion.mass[n - 1] += model.bit.inertia_kg_m2;
    let string_mass_kg = model.sections.iter().map(|s| s.density_kg_m3 * s.area_m2() * s.length_m).sum();
    Discretisation {
        axial,
        torsion,
        elements_per_section: per_section,
        string_mass_kg,
        top_inertia_kg_m2,
        top_mass_kg,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Section;

    #[test]
    fn split_is_proportional_with_largest_remainder() {
        assert_eq!(split_elements(&[3000.0], 20), vec![20]);
        assert_eq!(split_elements(&[2800.0, 200.0], 20), vec![19, 1]);
        assert_eq!(split_elements(&[1.0, 1.0, 1.0], 10), vec![4, 3, 3]);
        assert_eq!(split_elements(&[1000.0, 1.0, 1.0], 3), vec![1, 1, 1]);
        assert_eq!(split_elements(&[1000.0, 1.0, 1.0], 4), vec![2, 1, 1]);
        assert_eq!(split_elements(&[1.5, 2.5], 4), vec![2, 2]);
    }

    #[test]
    fn lumped_masses_add_up_to_the_string_and_bit() {
        let model = Model {
            sections: vec![
                Section { length_m: 2000.0, ..Section::default() },
                Section {
                    length_m: 1000.0,
                    outer_diameter_m: 0.17,
                    inner_diameter_m: 0.07,
                    ..Section::default()
                },
            ],
            bit: crate::model::Bit { mass_kg: 500.0, ..Default::default() },
            ..Model::default()
        };
        let d = discretise(&model, 9);
        assert_eq!(d.elements_per_section, vec![6, 3]);
        let total: f64 = d.axial.mass.iter().sum();
        // The table carries half of the top element.
        let top_half = model.sections[0].density_kg_m3 * model.sections[0].area_m2() * 2000.0 / 12.0;
        let expected = d.string_mass_kg + 500.0 - top_half;
        assert!((total - expected).abs() < 1e-9 * expected, "{total} vs {expected}");
    }

    #[test]
    fn stiffness_is_assembled_with_a_free_bit_end() {
        let c = Chain { mass: vec![1.0; 3], stiffness: vec![1.0, 2.0, 4.0] };
        assert_eq!(c.stiffness_diagonal(), vec![3.0, 6.0, 4.0]);
        assert_eq!(c.stiffness_off_diagonal(), vec![-2.0, -4.0]);
        assert!((c.series_stiffness() - 1.0 / 1.75).abs() < 1e-15);
    }
}
