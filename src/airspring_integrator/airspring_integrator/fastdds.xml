<?xml version="1.0" encoding="UTF-8"?>
<!--
  airspring's Fast DDS participant profile (Fast DDS 2.14, rmw_fastrtps_cpp): every participant
  re-announces itself every 0.5 s instead of every 3 s. A test's graph has six or more
  participants starting within a second or two; one that misses another's first announcements
  (five, 100 ms apart) matches it only at a periodic one. Six processes on one host, from the
  last one's node to every endpoint matched: 2.30-3.05 s in 4 of 5 repeats without this profile,
  0.000-0.83 s (median 0.003 s) with it (bench/discovery.py, its peers set-up with 6, on
  2026-12-17). Everything else is Fast DDS's default; the lease (20 s) is unchanged.

  `airspring run`, the test suite and the benchmarks use it through
  FASTRTPS_DEFAULT_PROFILES_FILE unless that is already set (or a DEFAULT_FASTRTPS_PROFILES.xml
  is in the working directory); on a lab host, export
  FASTRTPS_DEFAULT_PROFILES_FILE=<prefix>/share/airspring_integrator/fastdds.xml before
  `ros2 run` (docs/lab-network.md).
-->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <participant profile_name="airspring_discovery" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>500000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
