"""The test and benchmark domains keep every Fast DDS port below the kernel's ephemeral ports."""
from garment_insertion_ros.ros.domains import (DOMAIN_RANGE, PARTICIPANTS, ephemeral_port_floor, highest_port,
                                               safe_domain_range)


def test_on_linuxs_default_ephemeral_range_the_domains_are_the_ones_ros_calls_safe():
    assert safe_domain_range(32768) == range(1, 102)


def test_every_port_of_every_claimed_domain_lies_below_this_machines_ephemeral_ports():
    floor = ephemeral_port_floor()
    assert len(DOMAIN_RANGE) >= 20, 'too few domains for parallel tests and benchmarks'
    for domain_id in DOMAIN_RANGE:
        assert highest_port(domain_id) < floor
    # the participants' discovery ports are 7400 + 250 d + 10 + 2 p (RTPS 9.6.1.1), data ports one above
    assert highest_port(1) == 7400 + 250 + 10 + 2 * (PARTICIPANTS - 1) + 1


def test_a_wider_ephemeral_range_allows_more_domains_and_never_past_232():
    assert safe_domain_range(49152)[-1] == 166
    assert safe_domain_range(65536)[-1] == 232


def test_an_unreadable_port_range_falls_back_to_linuxs_default(tmp_path):
    assert ephemeral_port_floor(tmp_path / 'missing') == 32768
    (tmp_path / 'range').write_text('40000\t60999\n')
    assert ephemeral_port_floor(tmp_path / 'range') == 40000
