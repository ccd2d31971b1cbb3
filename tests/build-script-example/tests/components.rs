//! A model of components as generated code: it runs as the same system written flat,
//! and its instances' parameters are fields of `Params` under their mangled names.

use graphsim_build_script_example::{two_disks, two_disks_flat};

#[test]
fn the_generated_instances_run_as_the_flat_system() {
    let instanced = two_disks::simulation().unwrap().run("spin-up").unwrap();
    let flat = two_disks_flat::simulation()
        .unwrap()
        .run("spin-up")
        .unwrap();
    assert_eq!(instanced.time(), flat.time());
    for (a, b) in [("first.omega", "omega1"), ("second.twist", "twist2")] {
        let (x, y) = (instanced.output(a).unwrap(), flat.output(b).unwrap());
        let worst = x
            .iter()
            .zip(y)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max);
        assert!(worst <= 1e-12, "{a} against {b}: {worst:e}");
    }
    let p = two_disks::Params::default();
    assert_eq!((p.first__I, p.second__I, p.k_shaft), (0.4, 0.9, 35.0));
}
