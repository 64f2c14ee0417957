<?xml version="1.0" encoding="UTF-8"?>
<!-- rigloop DDS profile for a lab network WITHOUT multicast, SECURED (docs/security.md): the
     secured counterpart of discovery-server.xml / discovery-client.xml. Fast DDS 2.9.1 (Debian's)
     cannot secure a discovery server (secure discovery server support came with Fast DDS 2.10),
     so each participant finds the others through unicast initial peers: list every other host
     of the lab below. The security plugins are those of lab-network-secure.xml; rigloop adds the
     credentials' paths from dash-dash security DIR and dash-dash identity NAME (or
     RIGLOOP_SECURITY_DIR and RIGLOOP_IDENTITY) and refuses to start with this profile without
     them. Copy this file to each host; replace EDIT-ME-INTERFACE-ADDRESS (four times) with this
     host's lab address and EDIT-ME-PEER-ADDRESS with another host's; add one locator per further
     host (this host's own stays: its own nodes find each other through it). rigloop refuses to
     start while a placeholder is still in the file.
     Topic QoS: qos.xml beside this file (copy it along, or set RIGLOOP_DDS_QOS). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>udp_lab_peers</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <!-- Participant ids 0..31 on each peer host are tried (default 4). -->
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <interfaceWhiteList>
          <address>EDIT-ME-INTERFACE-ADDRESS</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="rigloop_participant">
      <rtps>
        <userTransports>
          <transport_id>udp_lab_peers</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <sendSocketBufferSize>4194304</sendSocketBufferSize>
        <listenSocketBufferSize>4194304</listenSocketBufferSize>
        <propertiesPolicy>
          <properties>
            <property><name>dds.sec.auth.plugin</name><value>builtin.PKI-DH</value></property>
            <property><name>dds.sec.access.plugin</name><value>builtin.Access-Permissions</value></property>
            <property><name>dds.sec.crypto.plugin</name><value>builtin.AES-GCM-GMAC</value></property>
          </properties>
        </propertiesPolicy>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>EDIT-ME-INTERFACE-ADDRESS</address></udpv4></locator>
        </defaultUnicastLocatorList>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>EDIT-ME-INTERFACE-ADDRESS</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>EDIT-ME-INTERFACE-ADDRESS</address></udpv4></locator>
            <locator><udpv4><address>EDIT-ME-PEER-ADDRESS</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
