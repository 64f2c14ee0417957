<?xml version="1.0" encoding="UTF-8"?>
<!-- rigloop DDS profile for a CLOSED lab network with multicast: UDPv4 on ONE interface that
     you choose. UNAUTHENTICATED AND UNENCRYPTED: any participant on the domain can read every
     drive and response and publish a drive that a rig plays. On a lab network use
     lab-network-secure.xml instead (docs/security.md); this one is for networks where every
     host is trusted. Copy this file, replace EDIT-ME-INTERFACE-ADDRESS with this host's address on the
     lab network (e.g. 192.168.10.21), and pass the copy with dash-dash dds-profile on every
     host. rigloop refuses to start while the placeholder is still in the file, so an unedited
     template never sends anything. Discovery multicasts on 239.255.0.1 over that interface
     only. Without multicast use discovery-server.xml / discovery-client.xml instead.
     Topic QoS: qos.xml beside this file (copy it along, or set RIGLOOP_DDS_QOS). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>udp_lab</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <interfaceWhiteList>
          <address>EDIT-ME-INTERFACE-ADDRESS</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="rigloop_participant">
      <rtps>
        <userTransports>
          <transport_id>udp_lab</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <sendSocketBufferSize>4194304</sendSocketBufferSize>
        <listenSocketBufferSize>4194304</listenSocketBufferSize>
      </rtps>
    </participant>
  </profiles>
</dds>
