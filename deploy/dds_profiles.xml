<?xml version="1.0" encoding="UTF-8"?>
<!-- Harrier DDS profiles (Fast DDS 2.9). QoS per topic: docs/design.md "QoS".
     A deadline is offered by the writer and requested by the reader; offered must be
     <= requested or the endpoints never match. Periods: measurement/state/command 5 ms
     (200 Hz), offered 2 periods and requested 4 so that scheduling jitter on a loaded
     2-core machine is reported (deadline-missed counters) without unmatching anything.
     Trajectory ownership is EXCLUSIVE: failover rests on its 50 ms deadline, since writer
     liveliness does not hand ownership over in 2.9.1 (eProsima/Fast-DDS#4373).
     Writers keep about a second of samples TRANSIENT_LOCAL: a reader that asks for it (the
     recorder) gets what was published while discovery was still matching it, so a
     recording starts at sequence 1; control readers stay VOLATILE, KEEP_LAST 1 and only
     ever see the newest sample. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <!-- UDPv4 only, no shared memory: a SIGSTOPped (hung) process's full shared-memory
         port stalled its peers' writers for the whole stop (measured: commands stopped
         for 1.09 s at io_bridge when a planner was stopped for 1 s); a full UDP socket
         only drops that peer's datagrams. It also works unchanged across hosts.
         non_blocking_send: a send to a peer whose link is down (its ARP unresolved) queues
         in the kernel against the socket's send buffer; once that is full a blocking
         sendto waits until ARP gives up, seconds later, and the loop that published waits
         with it (measured on the rig: io_bridge's 200 Hz loop froze 2.18 s, the tracker
         never matched io_bridge again after a 2 s cut). Non-blocking, such a datagram is
         dropped and reliability repairs it later. -->
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>harrier_udp</transport_id>
        <type>UDPv4</type>
        <non_blocking_send>true</non_blocking_send>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="harrier_participant" is_default_profile="true">
      <rtps>
        <userTransports><transport_id>harrier_udp</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <!-- A SIGKILLed peer is dropped after 1 s instead of the 20 s default. -->
            <leaseDuration><sec>1</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
            <initialAnnouncements><count>10</count><period><sec>0</sec><nanosec>50000000</nanosec></period></initialAnnouncements>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <data_writer profile_name="measurement_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>200</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <deadline><period><sec>0</sec><nanosec>10000000</nanosec></period></deadline>
      </qos>
    </data_writer>
    <data_reader profile_name="measurement_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>20000000</nanosec></period></deadline>
      </qos>
    </data_reader>
    <data_writer profile_name="truth_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>100</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <deadline><period><sec>0</sec><nanosec>10000000</nanosec></period></deadline>
      </qos>
    </data_writer>
    <data_reader profile_name="truth_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>20000000</nanosec></period></deadline>
      </qos>
    </data_reader>
    <data_writer profile_name="command_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>200</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <deadline><period><sec>0</sec><nanosec>10000000</nanosec></period></deadline>
      </qos>
    </data_writer>
    <data_reader profile_name="command_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>20000000</nanosec></period></deadline>
      </qos>
    </data_reader>
    <data_writer profile_name="state_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>200</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <deadline><period><sec>0</sec><nanosec>10000000</nanosec></period></deadline>
      </qos>
    </data_writer>
    <data_reader profile_name="state_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>20000000</nanosec></period></deadline>
      </qos>
    </data_reader>
    <data_writer profile_name="mission_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="mission_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>
    <!-- Customization: the newest version in force reaches a late joiner. -->
    <!-- The newest 8 versions (model::VersionFollower::kHeld), so that a late joiner also
         gets the content of the version in force when a newer one was refused. -->
    <data_writer profile_name="customization_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="customization_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>
    <!-- Each planner's version in force, kept for late joiners (a console started after the
         one that sent it exited; a restarted process). -->
    <data_writer profile_name="customization_in_force_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_writer>
    <!-- Both planners write the one vehicle instance: room for each one's sample. -->
    <data_reader profile_name="customization_in_force_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>
    <data_writer profile_name="trajectory_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>100</depth></historyQos></topic>
      <!-- A lost sample holds back the ones after it until it is repaired, and a repair
           waits for a heartbeat (3 s by default): every 10 ms, so that a repaired loss
           stays inside the 50 ms deadline instead of handing ownership over. -->
      <times><heartbeatPeriod><sec>0</sec><nanosec>10000000</nanosec></heartbeatPeriod></times>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <deadline><period><sec>0</sec><nanosec>50000000</nanosec></period></deadline>
        <ownership><kind>EXCLUSIVE</kind></ownership>
      </qos>
    </data_writer>
    <data_reader profile_name="trajectory_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>50000000</nanosec></period></deadline>
        <ownership><kind>EXCLUSIVE</kind></ownership>
      </qos>
    </data_reader>
    <data_writer profile_name="planner_status_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>10</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <deadline><period><sec>0</sec><nanosec>200000000</nanosec></period></deadline>
      </qos>
    </data_writer>
    <data_reader profile_name="planner_status_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>400000000</nanosec></period></deadline>
      </qos>
    </data_reader>
    <!-- Clock offset round trips (clock.idl): best effort and volatile, so that a
         retransmission never makes a round trip look long; the estimate keeps the
         shortest round trips. -->
    <data_writer profile_name="clock_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>16</depth></historyQos></topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="clock_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>16</depth></historyQos></topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_reader>
    <!-- harrier_record (services/record): one reader per recorded topic. A deep history
         so that a burst is never overwritten before the listener takes it (a keep-last-1
         reader can drop under load); no deadline requested (matches any writer).
         Durability and ownership kind are copied from the topic's writer profile in code:
         they must match the writers' or the endpoints never match. -->
    <data_reader profile_name="recorder_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>200</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_reader>
  </profiles>
</dds>
