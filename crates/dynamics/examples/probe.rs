use stickslip_dynamics::*;
fn main() {
    for ax in [true, false] { for n in [1u32, 5, 20, 50] { for rpm in [30.0, 50.0, 75.0, 120.0] {
        let mut model = Model::default();
        model.table.speed_rpm = rpm; model.axial.enabled = ax;
        let sim = Simulation { elements: n, ..Simulation::default() };
        let m = simulate(&model, &sim, Options::default()).unwrap().metrics;
        println!("axial {ax} n {n} rpm {rpm}: {:?} period {:?} sev {:.3} peakT {:.0} stick {:.3} minspd {:.1} maxspd {:.1}", m.regime, m.stick_slip_period_s, m.severity, m.peak_surface_torque_nm, m.stick_fraction, m.min_bit_speed_rpm, m.max_bit_speed_rpm);
    }}}
}
