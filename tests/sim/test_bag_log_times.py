"""The recorder logs each message at its own stamp (BagWriter.record): the log times of stamped
topics are sim time, the same on every rerun whatever order the messages arrived in; the two
unstamped action topics (feedback, status) are logged at the latest stamp recorded so far, which
does depend on the arrival order."""
from __future__ import annotations

from rosbags.highlevel import AnyReader

from deprover_sim.recording.bag import ALL_TOPICS as TOPICS
from deprover_sim.recording.bag import BagWriter, cdr_stamp_ns, project_typestore, stamped_first

STORE = project_typestore()


def _serialize(msgtype: str, **fields) -> bytes:
    from rosbags.typesys.stores.ros2_jazzy import builtin_interfaces__msg__Time as Time
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Header as Header
    if msgtype == 'rosgraph_msgs/msg/Clock':
        msg = STORE.types[msgtype](clock=Time(sec=fields['sec'], nanosec=fields['nsec']))
    elif msgtype == 'sensor_msgs/msg/Temperature':
        msg = STORE.types[msgtype](header=Header(stamp=Time(sec=fields['sec'], nanosec=fields['nsec']), frame_id='b'),
                                   temperature=30.0, variance=0.0)
    else:
        raise KeyError(msgtype)
    return bytes(STORE.serialize_cdr(msg, msgtype))


def test_every_icd_type_with_a_header_or_time_first_is_stamped_and_the_action_parts_are_not():
    stamped = {topic for topic, (msgtype, _) in TOPICS.items() if stamped_first(STORE, msgtype)}
    assert {'/clock', '/imu', '/joint_states', '/temperature', '/contact_switches', '/sun_sensor',
            '/truth/rover_state', '/attitude', '/deployment_cmd', '/motor/pwm', '/controller/state',
            '/events', '/diagnostics'} <= stamped
    assert '/hop/_action/feedback' not in stamped and '/hop/_action/status' not in stamped


def test_the_leading_stamp_is_read_from_the_cdr_bytes():
    data = _serialize('sensor_msgs/msg/Temperature', sec=3, nsec=250_000_000)
    assert cdr_stamp_ns(data) == 3_250_000_000
    assert cdr_stamp_ns(_serialize('rosgraph_msgs/msg/Clock', sec=7200, nsec=20)) == 7_200_000_000_020


def test_messages_are_logged_at_their_stamps_in_any_arrival_order(tmp_path):
    topics = {'/temperature': TOPICS['/temperature'], '/clock': TOPICS['/clock'],
              '/hop/_action/status': TOPICS['/hop/_action/status']}
    status = STORE.types['action_msgs/msg/GoalStatusArray'](status_list=[])
    status_cdr = bytes(STORE.serialize_cdr(status, 'action_msgs/msg/GoalStatusArray'))
    bag = BagWriter(tmp_path / 'bag', topics, STORE)
    arrivals = [('/temperature', _serialize('sensor_msgs/msg/Temperature', sec=2, nsec=0)),
                ('/clock', _serialize('rosgraph_msgs/msg/Clock', sec=1, nsec=500)),    # late: an older stamp
                ('/hop/_action/status', status_cdr),                                  # no stamp: the latest seen
                ('/clock', _serialize('rosgraph_msgs/msg/Clock', sec=5, nsec=0))]
    for topic, data in arrivals:
        bag.record(topic, data)
    bag.close()
    with AnyReader([tmp_path / 'bag']) as reader:
        logged = sorted((t, c.topic) for c, t, _ in reader.messages())
    assert logged == [(1_000_000_500, '/clock'), (2_000_000_000, '/hop/_action/status'),
                      (2_000_000_000, '/temperature'), (5_000_000_000, '/clock')]


def test_a_killed_writer_leaves_every_message_older_than_a_second_on_disk(tmp_path):
    # 10 s of 50 Hz /temperature: at each moment the file (never closed) holds every message
    # logged more than CHUNK_SPAN_NS before the newest, in complete chunks
    from deprover_sim.recording.bag import CHUNK_SPAN_NS
    from deprover_sim.recording.salvage import scan_mcap
    bag = BagWriter(tmp_path / 'bag', {'/temperature': TOPICS['/temperature']}, STORE)
    mcap = next((tmp_path / 'bag').glob('*.mcap'))
    worst = 0
    for i in range(500):
        t_ns = i * 20_000_000
        bag.record('/temperature', _serialize('sensor_msgs/msg/Temperature', sec=t_ns // 10**9, nsec=t_ns % 10**9))
        on_disk = scan_mcap(mcap)
        newest_on_disk = max((t for _, t, _ in on_disk.messages), default=-1)
        assert not on_disk.closed and on_disk.readable_bytes <= on_disk.size_bytes
        worst = max(worst, t_ns - newest_on_disk)
    # the chunk closes with the first message a second after its first: at most a second open
    assert worst == CHUNK_SPAN_NS, worst
    bag.flush()                                   # the wall-clock flush: everything so far
    assert len(scan_mcap(mcap).messages) == 500
    bag.close()
    assert scan_mcap(mcap).closed


def _rosbags_reference(path, topics, messages) -> None:
    """The same messages through rosbags' own Writer.write, a chunk closed once its messages
    span CHUNK_SPAN_NS (the recorder's rule) or, by rosbags itself, past 1 MiB."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from deprover_sim.recording.bag import CHUNK_SPAN_NS
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    conns = {topic: writer.add_connection(topic, msgtype, typestore=STORE) for topic, (msgtype, _) in topics.items()}
    for topic, t_ns, data in messages:
        writer.write(conns[topic], t_ns, data)
        chunk = writer.storage.chunk
        if chunk.message_end_time - chunk.message_start_time >= CHUNK_SPAN_NS:
            writer.storage.close_chunk()
    writer.close()


def _chunks(mcap: bytes) -> int:
    from deprover_sim.recording.salvage import scan_mcap
    import tempfile
    from pathlib import Path
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / 'x.mcap'
        path.write_bytes(mcap)
        return scan_mcap(path).chunks


def test_the_batched_writer_keeps_rosbags_chunks_past_a_mebibyte_and_a_second(tmp_path):
    # 50 kB payloads at 50 Hz for 3 s (chunks closed by size, ~21 messages each) with a small
    # stamped stream beside them (chunks closed by their 1 s span): the same chunks, the same bytes
    topics = {'/temperature': TOPICS['/temperature'], '/clock': TOPICS['/clock']}
    big = bytes(range(256)) * 200
    messages = []
    for i in range(150):
        t_ns = i * 20_000_000
        messages.append(('/temperature', t_ns, big[i % 7:]))
        if i % 3 == 0:
            messages.append(('/clock', t_ns + 5, _serialize('rosgraph_msgs/msg/Clock', sec=0, nsec=t_ns + 5)))
    bag = BagWriter(tmp_path / 'ours' / 'bag', topics, STORE)
    for topic, t_ns, data in messages:
        bag.write(topic, t_ns, data)
    bag.close()
    (tmp_path / 'ref').mkdir()
    _rosbags_reference(tmp_path / 'ref' / 'bag', topics, messages)
    ours, ref = (next((tmp_path / name / 'bag').glob('*.mcap')).read_bytes() for name in ('ours', 'ref'))
    assert _chunks(ref) > 7 and _chunks(ours) == _chunks(ref)
    assert ours == ref
    assert {t: c.count for t, c in bag.counts.items()} == {'/temperature': 150, '/clock': 50}


def test_the_batched_writer_writes_the_bytes_rosbags_writes(tmp_path):
    # BagWriter queues messages and packs the MCAP records itself (one struct.pack each): the
    # file must be byte for byte what rosbags' Writer.write gives, out-of-order stamps included
    topics = {'/temperature': TOPICS['/temperature'], '/clock': TOPICS['/clock']}
    messages = []
    for i in range(40):
        t_ns = (i * 20_000_000) if i % 7 else max(0, i * 20_000_000 - 50_000_000)
        messages.append(('/temperature', t_ns, _serialize('sensor_msgs/msg/Temperature', sec=0, nsec=t_ns)))
        messages.append(('/clock', t_ns + 1, _serialize('rosgraph_msgs/msg/Clock', sec=0, nsec=t_ns + 1)))
    bag = BagWriter(tmp_path / 'ours' / 'bag', topics, STORE)
    for topic, t_ns, data in messages:
        bag.write(topic, t_ns, data)
    assert bag.pending_counts() == {'/temperature': 40, '/clock': 40}
    bag.close()
    assert {t: c.count for t, c in bag.counts.items()} == {'/temperature': 40, '/clock': 40}
    (tmp_path / 'ref').mkdir()
    _rosbags_reference(tmp_path / 'ref' / 'bag', topics, messages)
    ours, ref = (next((tmp_path / name / 'bag').glob('*.mcap')).read_bytes() for name in ('ours', 'ref'))
    assert len(ours) == len(ref) and ours == ref


def test_a_signal_during_a_chunk_write_is_delivered_after_it():
    # the recorder's nodes turn SIGINT into KeyboardInterrupt; inside signals_deferred it must not
    # land (half a record would misalign the file), from this thread or any other, and it must
    # not be lost
    import os
    import signal
    import threading
    import time

    import pytest

    from deprover_sim.recording.bag import signals_deferred
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        for sender in ('this thread', 'another thread'):
            reached = []
            with pytest.raises(KeyboardInterrupt):
                with signals_deferred():
                    if sender == 'this thread':
                        signal.raise_signal(signal.SIGINT)
                    else:
                        t = threading.Thread(target=os.kill, args=(os.getpid(), signal.SIGINT))
                        t.start()
                        t.join()
                    deadline = time.monotonic() + 0.2
                    while time.monotonic() < deadline:       # bytecodes run: a handler could fire
                        pass
                    reached.append(sender)
            assert reached == [sender]
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, old)
