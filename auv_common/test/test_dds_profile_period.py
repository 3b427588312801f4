"""The participants' announcement period under an environment (pure): the project's
profile, none, or one that cannot be read."""
from auv_common.ros.dds_profile import FASTDDS_ANNOUNCEMENT_S, announcement_period, with_profile


def test_the_projects_profile_announces_every_half_second():
    assert announcement_period(with_profile({})) == 0.5


def test_without_a_profile_or_with_an_unreadable_one_fast_dds_s_own():
    assert announcement_period({}) == FASTDDS_ANNOUNCEMENT_S == 3.0
    assert announcement_period({'FASTRTPS_DEFAULT_PROFILES_FILE': '/nonexistent.xml'}) == 3.0


def test_a_users_profile_is_read(tmp_path):
    xml = tmp_path / 'p.xml'
    xml.write_text('<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">'
                   '<participant profile_name="x" is_default_profile="true"><rtps><builtin>'
                   '<discovery_config><leaseAnnouncement><sec>1</sec><nanosec>250000000'
                   '</nanosec></leaseAnnouncement></discovery_config></builtin></rtps>'
                   '</participant></profiles>')
    assert announcement_period({'FASTRTPS_DEFAULT_PROFILES_FILE': str(xml)}) == 1.25
