<?xml version="1.0" encoding="UTF-8"?>
<!-- rigloop DDS profile: shared memory only. Sends no network packets at all; every node must
     run on this host. 32 MB segments carry whole drive files (8 MB for 10^6 samples).
     Shared memory lives in /dev/shm and crosses network namespaces: give parallel runs
     distinct domain ids (dash-dash dds-domain). Topic QoS: qos.xml beside this file. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>shm_only</transport_id>
        <type>SHM</type>
        <segment_size>33554432</segment_size>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="rigloop_participant">
      <rtps>
        <userTransports>
          <transport_id>shm_only</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
