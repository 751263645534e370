//! Trace ids travel in the headers of real iceoryx2 messages, and receivers take them on.

use flotilla_transports::trace::{self, TraceContext, TraceEventKind};
use flotilla_transports::{
    Deployment, EncodedPublisher, EncodedSubscriber, EncodedTopic, Publisher, Subscriber, Topic,
    TopicLimits,
};

fn deployment(stem: &str) -> Deployment {
    Deployment::new(&format!("{stem}{}", std::process::id())).unwrap()
}

#[test]
fn a_trace_id_set_before_a_send_is_read_back_by_the_subscriber() {
    let deployment = deployment("ttrace");
    let node = deployment.node("test").unwrap();
    let topic = Topic::<u64>::new("test/trace/fixed", TopicLimits::COMMANDS);
    let subscriber = Subscriber::open(&node, &topic).unwrap();
    let publisher = Publisher::open(&node, &topic).unwrap();
    let id = trace::begin("test");
    publisher.send(7).unwrap();
    trace::clear();
    let sample = subscriber.try_recv().unwrap().unwrap();
    assert_eq!(*sample.payload(), 7);
    assert_eq!(sample.user_header().trace, id);
    assert_eq!(sample.user_header().trace_hops, 1);
    // The receiver took the trace on: what it sends next carries it one hop further.
    assert_eq!(trace::current(), TraceContext { id, hops: 1 });
    drop((sample, subscriber, publisher, node));
    trace::clear();
    deployment.remove_files().unwrap();
}

#[test]
fn an_untraced_message_carries_trace_zero_and_leaves_the_receivers_trace_alone() {
    let deployment = deployment("tuntraced");
    let node = deployment.node("test").unwrap();
    let topic = Topic::<u64>::new("test/trace/untraced", TopicLimits::COMMANDS);
    let subscriber = Subscriber::open(&node, &topic).unwrap();
    let publisher = Publisher::open(&node, &topic).unwrap();
    trace::clear();
    publisher.send(8).unwrap();
    let sample = subscriber.try_recv().unwrap().unwrap();
    assert_eq!(sample.user_header().trace, 0);
    assert_eq!(sample.user_header().trace_hops, 0);
    assert_eq!(trace::current().id, 0);
    drop((sample, subscriber, publisher, node));
    deployment.remove_files().unwrap();
}

#[test]
fn an_encoded_message_carries_its_trace_and_both_ends_are_recorded_with_one_port_and_seq() {
    let deployment = deployment("tencodedtrace");
    let node = deployment.node("test").unwrap();
    let topic = EncodedTopic::<String>::new("test/trace/encoded", TopicLimits::COMMANDS, 64);
    let subscriber = EncodedSubscriber::open(&node, &topic).unwrap();
    let mut publisher = EncodedPublisher::open(&node, &topic).unwrap();
    let id = trace::begin("test");
    publisher.send(&"replan".to_owned()).unwrap();
    trace::clear();
    assert_eq!(subscriber.next().unwrap().as_deref(), Some("replan"));
    assert_eq!(trace::current().id, id);
    trace::clear();
    // Other tests of this binary record too: keep this trace's events.
    let (events, _) = trace::drain();
    let ours: Vec<_> = events.into_iter().filter(|e| e.trace == id).collect();
    let kinds: Vec<_> = ours.iter().map(|e| e.kind).collect();
    assert_eq!(
        kinds,
        [
            TraceEventKind::Begin,
            TraceEventKind::Send,
            TraceEventKind::Receive
        ]
    );
    let (send, receive) = (&ours[1], &ours[2]);
    assert_eq!(send.topic, "test/trace/encoded");
    assert_eq!((send.publisher, send.seq), (receive.publisher, receive.seq));
    assert!(send.publisher != 0 && send.seq == 1);
    assert!(receive.unix_ns >= send.unix_ns);
    drop((subscriber, publisher, node));
    deployment.remove_files().unwrap();
}
