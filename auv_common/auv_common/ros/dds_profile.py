"""The project's Fast DDS profile (fastdds_profiles.xml), for the processes it starts.

Why: a reliable writer learns that its last samples arrived from the readers'
acknowledgements, which answer its heartbeats; Fast DDS sends the periodic one every
3 s, and a piggybacked one comes only with every second sample. A node that stops waits
for those acknowledgements (node_main.wait_for_acks, so a normal stop loses nothing), so
a stop after an unacknowledged last sample waited the full 2 s time-out (the probe in
test/test_dds_profile.py, run without the profile, sees False for every other sample;
make bench shows the lockstep run's fixed overhead). With a 100 ms heartbeat the last
samples are acknowledged within one period.

Participants announce themselves every 0.5 s instead of Fast DDS's 3 s: when two nodes
miss each other's first announcements at start-up, they find each other at the next one.
In real time that had kept the controller from answering t = 0 for 2.4-2.7 s (the plant
waits for that answer; bench/realtime_loop.py reports it as start_wait_s): in 2 of 12
runs of ``realtime_loop.py --rates 500,500,500,500 --duration 2`` without this part of
the profile, never more than 0.29 s in 12 with it.

Reliable writers ignore a NACK for a sample sent less than 50 ms ago (Fast DDS: 0 s).
The timer behind it restarts with every sample sent to a reliable reader, and with 0 s
it expires at once: the participant's event thread woke for every sample to every
reliable reader. In lockstep that is the recorder's reliable readers of odometry,
/clock, command and estimate, several wake-ups per step on the CPU the plant and the
controller share (``bench/lockstep.py``: steps per second, with and without this line
of the profile via ``FASTRTPS_DEFAULT_PROFILES_FILE``). With 50 ms it fires at most 20
times a second per reader; a sample truly lost is resent after the next heartbeat
(100 ms), well within the writers' history (qos.HISTORY_S).

Nothing else changes: rmw_fastrtps applies each publisher's ROS QoS, the domain and the
discovery range on top of the profile.

A profile the user set (``FASTRTPS_DEFAULT_PROFILES_FILE``) is kept: theirs wins.
"""
from __future__ import annotations

import xml.etree.ElementTree as ElementTree
from collections.abc import Mapping
from pathlib import Path

PROFILES_ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'
PROFILES_FILE = Path(__file__).with_name('fastdds_profiles.xml')
FASTDDS_ANNOUNCEMENT_S = 3.0      # Fast DDS's own participant announcement period


def with_profile(env: Mapping[str, str]) -> dict[str, str]:
    """``env`` with the project's profile file, unless ``env`` names one already."""
    out = dict(env)
    if not out.get(PROFILES_ENV) and PROFILES_FILE.is_file():
        out[PROFILES_ENV] = str(PROFILES_FILE)
    return out


def announcement_period(env: Mapping[str, str]) -> float:
    """Seconds between a participant's announcements under ``env``: the default
    participant profile's leaseAnnouncement in the Fast DDS profile file it names, else
    Fast DDS's own 3 s (also for a file that cannot be read). A participant that missed
    the first announcements of another finds it within this long."""
    path = env.get(PROFILES_ENV) or env.get('FASTDDS_DEFAULT_PROFILES_FILE')
    if not path:
        return FASTDDS_ANNOUNCEMENT_S
    try:
        root = ElementTree.parse(path).getroot()
    except (OSError, ElementTree.ParseError):
        return FASTDDS_ANNOUNCEMENT_S
    for participant in root.iter():
        if not participant.tag.endswith('participant') or \
                participant.get('is_default_profile') != 'true':
            continue
        for element in participant.iter():
            if element.tag.endswith('leaseAnnouncement'):
                parts = {child.tag.rsplit('}', 1)[-1]: child.text for child in element}
                try:
                    return float(parts.get('sec') or 0) + float(parts.get('nanosec') or 0) / 1e9
                except ValueError:
                    return FASTDDS_ANNOUNCEMENT_S
    return FASTDDS_ANNOUNCEMENT_S
