//! Whatever a plan request holds (any blueprint text, any seed), the planner answers it with
//! its id, a plan its blueprint accepts or the reason there is none, and never panics.

use flotilla_assembly_planner::{answer, from_wire};
use flotilla_messages::planner::{PlanRequest, SeedWish};
use flotilla_planning::{check, Blueprint};
use proptest::prelude::*;

fn blueprint() -> impl Strategy<Value = String> {
    prop::collection::vec(
        prop_oneof![
            4 => Just("[]"),
            2 => Just(" "),
            1 => Just("##"),
            1 => Just("\n"),
            1 => Just("x"),
            1 => Just("["),
        ],
        0..24,
    )
    .prop_map(|parts| parts.concat())
}

fn seed() -> impl Strategy<Value = SeedWish> {
    prop_oneof![
        Just(SeedWish::LeastHeight),
        Just(SeedWish::FixedEnd),
        (0u32..12).prop_map(SeedWish::Site),
        Just(SeedWish::Site(u32::MAX)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn any_plan_request_is_answered_with_its_id_and_a_plan_that_checks_or_a_reason(
        id in any::<u64>(), text in blueprint(), seed in seed()
    ) {
        let answer = answer(&PlanRequest { id, blueprint: text.clone(), seed });
        prop_assert_eq!(answer.id, id);
        if let Ok(plan) = &answer.plan {
            let blueprint = Blueprint::parse(&text).expect("a plan comes from a blueprint that parses");
            prop_assert_eq!(check(&blueprint, &from_wire(plan)), Ok(()));
        }
    }
}
