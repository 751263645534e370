//! Encoded topics over real iceoryx2 shared memory.

use flotilla_transports::encoded::BytesPublisher;
use flotilla_transports::{Deployment, EncodedPublisher, EncodedSubscriber, EncodedTopic, TopicLimits};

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
