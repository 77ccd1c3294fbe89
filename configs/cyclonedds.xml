<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS 0.10 configuration for smnet with server and clients on one host, over loopback
     (BusOptions::config_file, or CYCLONEDDS_URI=file://$PWD/configs/cyclonedds.xml for other DDS tools).
     Cyclone 0.10.2 reads it without a warning. Topics and QoS: docs/protocol.md. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces>
        <!-- Loopback only: nothing of smnet leaves the host. -->
        <NetworkInterface name="lo"/>
      </Interfaces>
      <!-- Loopback has no multicast: unicast only (otherwise Cyclone turns multicast off itself, with a warning). -->
      <AllowMulticast>false</AllowMulticast>
      <!-- Largest UDP datagram Cyclone sends, bytes: near the UDP limit, so a MiB-sized chunk takes few datagrams. -->
      <MaxMessageSize>65500B</MaxMessageSize>
      <!-- Payload of one DATA_FRAG submessage, bytes: one fragment per datagram, with room for the headers. -->
      <FragmentSize>62000B</FragmentSize>
    </General>
    <Discovery>
      <!-- Without multicast each process takes the next free participant index, which fixes its discovery port. -->
      <ParticipantIndex>auto</ParticipantIndex>
      <!-- Indices 0-31: up to 32 smnet processes per domain on the host (the default allows 10). -->
      <MaxAutoParticipantIndex>31</MaxAutoParticipantIndex>
      <Peers>
        <!-- Discovery goes to the ports of those indices on this host. -->
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
    <Internal>
      <!-- Kernel receive buffer of each socket: ask for 4 MiB, so the fragments of a burst of chunks are not
           dropped, but start with what the kernel allows (Linux's default net.core.rmem_max is 208 KiB;
           sysctl -w net.core.rmem_max=4194304 gives the full size; lost fragments are resent either way). -->
      <SocketReceiveBufferSize min="default" max="4MiB"/>
      <Watermarks>
        <!-- Unacknowledged bytes a writer holds before a write blocks (up to BusOptions::max_blocking_s):
             room for dozens of chunks in flight. -->
        <WhcHigh>64MiB</WhcHigh>
      </Watermarks>
    </Internal>
  </Domain>
</CycloneDDS>
