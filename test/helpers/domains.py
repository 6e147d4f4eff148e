"""A ROS_DOMAIN_ID per test that no other test (of this or a parallel run) holds at the same time: the
package's own lease (garment_insertion_ros/ros/domains.py), which the pipeline benchmark uses too, so a
benchmark and a test never share a domain."""
from garment_insertion_ros.ros.domains import DOMAIN_RANGE, LOCK_DIR, DomainLease, claim_domain  # noqa: F401
