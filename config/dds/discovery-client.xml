<?xml version="1.0" encoding="UTF-8"?>
<!-- rigloop node profile for discovery through a server (discovery-server.xml): no multicast.
     UNAUTHENTICATED AND UNENCRYPTED, for closed networks only (docs/security.md; Fast DDS 2.9.1
     cannot secure a discovery server: the secured lab uses lab-peers-secure.xml).
     As shipped the server is 127.0.0.1:11811 and this node speaks on 127.0.0.1 only. For a lab
     network, replace the server address by the server host's lab address and the interface
     address by this host's lab address. Topic QoS: qos.xml beside this file. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>udp_ds_client</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="rigloop_participant">
      <rtps>
        <userTransports>
          <transport_id>udp_ds_client</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <sendSocketBufferSize>4194304</sendSocketBufferSize>
        <listenSocketBufferSize>4194304</listenSocketBufferSize>
        <builtin>
          <discovery_config>
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41">
                <metatrafficUnicastLocatorList>
                  <locator><udpv4><address>127.0.0.1</address><port>11811</port></udpv4></locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
