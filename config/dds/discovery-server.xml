<?xml version="1.0" encoding="UTF-8"?>
<!-- rigloop discovery server for networks without multicast.
     UNAUTHENTICATED AND UNENCRYPTED, for closed networks only (docs/security.md; Fast DDS 2.9.1
     cannot secure a discovery server: the secured lab uses lab-peers-secure.xml). Run it on one host with
       fastdds discovery -x rigloop_discovery_server@config/dds/discovery-server.xml
     As shipped it listens on 127.0.0.1:11811 (all nodes on this host). For a lab network,
     replace 127.0.0.1 below by the server host's lab address, and the address in
     discovery-client.xml by the same. The GUID prefix must match the client profile. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>udp_ds_server</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="rigloop_discovery_server">
      <rtps>
        <prefix>44.53.00.5f.45.50.52.4f.53.49.4d.41</prefix>
        <userTransports>
          <transport_id>udp_ds_server</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <discoveryProtocol>SERVER</discoveryProtocol>
          </discovery_config>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address><port>11811</port></udpv4></locator>
          </metatrafficUnicastLocatorList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
