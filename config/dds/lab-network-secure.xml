<?xml version="1.0" encoding="UTF-8"?>
<!-- rigloop DDS profile for a lab network, SECURED (the recommended lab profile; docs/security.md).
     UDPv4 with multicast discovery on ONE interface that you choose, as lab-network.xml, plus
     OMG DDS Security through Fast DDS's builtin plugins:
       PKI-DH              every participant proves its identity with a certificate of the lab's
                           identity CA; a participant without one is ignored
       Access-Permissions  each identity may publish and subscribe only its role's topics, as its
                           permissions document (signed by the lab's permissions CA) says; the
                           governance document makes discovery, liveliness, every RTPS message
                           and every topic's data encrypted and access-controlled
       AES-GCM-GMAC        the encryption and message authentication
     The files come from `rigloop security init DIR`; rigloop adds their paths to the properties
     below from dash-dash security DIR and dash-dash identity NAME (or RIGLOOP_SECURITY_DIR and
     RIGLOOP_IDENTITY) and refuses to start with this profile without them.
     Copy this file, replace EDIT-ME-INTERFACE-ADDRESS with this host's address on the lab
     network (e.g. 192.168.10.21), and pass the copy with dash-dash dds-profile on every host.
     rigloop refuses to start while the placeholder is still in the file.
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
        <propertiesPolicy>
          <properties>
            <property><name>dds.sec.auth.plugin</name><value>builtin.PKI-DH</value></property>
            <property><name>dds.sec.access.plugin</name><value>builtin.Access-Permissions</value></property>
            <property><name>dds.sec.crypto.plugin</name><value>builtin.AES-GCM-GMAC</value></property>
          </properties>
        </propertiesPolicy>
      </rtps>
    </participant>
  </profiles>
</dds>
