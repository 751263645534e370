//! Encoded topics over real iceoryx2 shared memory.

use flotilla_transports::encoded::BytesPublisher;
use flotilla_transports::{
    Deployment, EncodedPublisher, EncodedSubscriber, EncodedTopic, TopicLimits,
};

#[test]
fn next_skips_malformed_messages_and_returns_the_well_formed_ones() {
    let deployment = Deployment::new(&format!("tencoded{}", std::process::id())).unwrap();
    let node = deployment.node("test").unwrap();
    let topic = EncodedTopic::<(u32, String)>::new("test/encoded", TopicLimits::STATE, 64);
    let subscriber = EncodedSubscriber::open(&node, &topic).unwrap();
    let mut publisher = EncodedPublisher::open(&node, &topic).unwrap();
    let garbage = BytesPublisher::open(&node, topic.name(), TopicLimits::STATE, 64).unwrap();
    garbage.send(&[0xff, 0xff, 0xff]).unwrap();
    publisher.send(&(7, "seven".to_owned())).unwrap();
    garbage.send(&[]).unwrap();
    publisher.send(&(8, "eight".to_owned())).unwrap();
    assert_eq!(subscriber.next().unwrap(), Some((7, "seven".to_owned())));
    assert_eq!(subscriber.next().unwrap(), Some((8, "eight".to_owned())));
    assert_eq!(subscriber.next().unwrap(), None);
    drop((subscriber, publisher, garbage, node));
    deployment.remove_files().unwrap();
}

#[test]
fn a_commands_topic_keeps_a_whole_fleets_burst_where_a_state_topic_keeps_its_newest() {
    let deployment = Deployment::new(&format!("tburst{}", std::process::id())).unwrap();
    let node = deployment.node("test").unwrap();
    let received = |name: &str, limits: TopicLimits| {
        let topic = EncodedTopic::<u32>::new(name, limits, 64);
        let subscriber = EncodedSubscriber::open(&node, &topic).unwrap();
        let mut publisher = EncodedPublisher::open(&node, &topic).unwrap();
        for boat in 0..200u32 {
            publisher.send(&boat).unwrap();
        }
        std::iter::from_fn(|| subscriber.next().unwrap()).collect::<Vec<_>>()
    };
    assert_eq!(
        received("test/commands", TopicLimits::COMMANDS),
        (0..200).collect::<Vec<_>>()
    );
    let state = received("test/state", TopicLimits::STATE);
    assert_eq!(
        state,
        (200 - TopicLimits::STATE.subscriber_buffer as u32..200).collect::<Vec<_>>()
    );
    drop(node);
    deployment.remove_files().unwrap();
}

#[test]
fn removing_a_deployments_files_leaves_those_of_a_prefix_it_begins() {
    let short = Deployment::new(&format!("trm{}", std::process::id())).unwrap();
    let long = Deployment::new(&format!("trm{}_x", std::process::id())).unwrap();
    let node = long.node("test").unwrap();
    let topic = EncodedTopic::<u32>::new("test/removal", TopicLimits::STATE, 64);
    let mut publisher = EncodedPublisher::open(&node, &topic).unwrap();
    short.remove_files().unwrap();
    // A restarted listener opens the service anew: it finds the publisher only if the
    // service's files are still there.
    let subscriber = EncodedSubscriber::open(&node, &topic).unwrap();
    publisher.send(&7).unwrap();
    assert_eq!(
        subscriber.next().unwrap(),
        Some(7),
        "the longer prefix's service still works"
    );
    drop((subscriber, publisher, node));
    assert!(
        long.remove_files().unwrap() > 0,
        "the longer prefix's own removal finds its files"
    );
}

#[test]
fn a_message_filled_in_place_arrives_as_written_at_a_size_beyond_the_first_segment() {
    use flotilla_transports::encoded::BytesSubscriber;
    let deployment = Deployment::new(&format!("tfill{}", std::process::id())).unwrap();
    let node = deployment.node("test").unwrap();
    let subscriber = BytesSubscriber::open(&node, "test/fill", TopicLimits::STATE).unwrap();
    let publisher = BytesPublisher::open(&node, "test/fill", TopicLimits::STATE, 64).unwrap();
    let len = 1 << 20;
    publisher
        .send_with(len, |bytes| {
            assert!(bytes.iter().all(|&b| b == 0), "loaned zeroed");
            bytes[0] = 7;
            bytes[len - 1] = 9;
        })
        .unwrap();
    let received = subscriber
        .try_recv_with(|bytes| (bytes.len(), bytes[0], bytes[len - 1]))
        .unwrap();
    assert_eq!(received, Some((len, 7, 9)));
    drop((subscriber, publisher, node));
    deployment.remove_files().unwrap();
}
