<?xml version='1.0' encoding='utf-8'?>
<UANodeSet xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xmlns:uax="http://opcfoundation.org/UA/2008/02/Types.xsd" xmlns:xsd="http://www.w3.org/2001/XMLSchema" xmlns="http://opcfoundation.org/UA/2011/03/UANodeSet.xsd">
  <NamespaceUris>
    <Uri>urn:emma:drive-controller</Uri>
  </NamespaceUris>
  <Aliases>
    <Alias Alias="Boolean">i=1</Alias>
    <Alias Alias="UInt16">i=5</Alias>
    <Alias Alias="UInt32">i=7</Alias>
    <Alias Alias="Double">i=11</Alias>
    <Alias Alias="String">i=12</Alias>
    <Alias Alias="Organizes">i=35</Alias>
    <Alias Alias="HasModellingRule">i=37</Alias>
    <Alias Alias="HasTypeDefinition">i=40</Alias>
    <Alias Alias="HasProperty">i=46</Alias>
    <Alias Alias="HasComponent">i=47</Alias>
    <Alias Alias="Argument">i=296</Alias>
    <Alias Alias="Range">i=884</Alias>
    <Alias Alias="EUInformation">i=887</Alias>
  </Aliases>
  <UAObject NodeId="ns=1;s=EmmaArm" BrowseName="1:EmmaArm" ParentNodeId="i=85">
    <DisplayName>EmmaArm</DisplayName>
    <Description>The EMMA arm's drive controller: its setpoints, its feedback, its joints.</Description>
    <References>
      <Reference ReferenceType="Organizes" IsForward="false">i=85</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Setpoints</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Feedback</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Simulation</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints</Reference>
    </References>
  </UAObject>
  <UAObject NodeId="ns=1;s=EmmaArm.Setpoints" BrowseName="1:Setpoints" ParentNodeId="ns=1;s=EmmaArm">
    <DisplayName>Setpoints</DisplayName>
    <Description>Setpoints</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Setpoints.Angles</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Setpoints.Velocities</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Setpoints.Enable</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Setpoints.EStop</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Setpoints.Sequence</Reference>
    </References>
  </UAObject>
  <UAVariable NodeId="ns=1;s=EmmaArm.Setpoints.Angles" BrowseName="1:Angles" ParentNodeId="ns=1;s=EmmaArm.Setpoints" ValueRank="0" DataType="Double" AccessLevel="3" UserAccessLevel="3">
    <DisplayName>Angles</DisplayName>
    <Description>The 20 commanded joint angles, in the station's joint order.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Setpoints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Setpoints.Angles.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Setpoints.Angles.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Setpoints.Angles.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Setpoints.Angles" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Setpoints.Angles</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Setpoints.Angles.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Setpoints.Angles" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Setpoints.Angles</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Setpoints.Velocities" BrowseName="1:Velocities" ParentNodeId="ns=1;s=EmmaArm.Setpoints" ValueRank="0" DataType="Double" AccessLevel="3" UserAccessLevel="3">
    <DisplayName>Velocities</DisplayName>
    <Description>The 20 commanded joint velocities (feed-forward).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Setpoints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Setpoints.Velocities.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Setpoints.Velocities.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Setpoints.Velocities.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Setpoints.Velocities" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Setpoints.Velocities</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Setpoints.Velocities.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Setpoints.Velocities" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Setpoints.Velocities</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Setpoints.Enable" BrowseName="1:Enable" ParentNodeId="ns=1;s=EmmaArm.Setpoints" DataType="Boolean" AccessLevel="3" UserAccessLevel="3">
    <DisplayName>Enable</DisplayName>
    <Description>Drives on. False: every joint ramps to a stop and holds on its brake. A stop (watchdog, e-stop, fault) is left only when Enable rises again.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Setpoints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Setpoints.EStop" BrowseName="1:EStop" ParentNodeId="ns=1;s=EmmaArm.Setpoints" DataType="Boolean" AccessLevel="3" UserAccessLevel="3">
    <DisplayName>EStop</DisplayName>
    <Description>The e-stop: every joint ramps to a stop and holds on its brake.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Setpoints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Setpoints.Sequence" BrowseName="1:Sequence" ParentNodeId="ns=1;s=EmmaArm.Setpoints" DataType="UInt32" AccessLevel="3" UserAccessLevel="3">
    <DisplayName>Sequence</DisplayName>
    <Description>One more each tick (wraps at 2^32); written last in the same Write as the rest, it makes the block a new setpoint.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Setpoints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAObject NodeId="ns=1;s=EmmaArm.Feedback" BrowseName="1:Feedback" ParentNodeId="ns=1;s=EmmaArm">
    <DisplayName>Feedback</DisplayName>
    <Description>Feedback</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Feedback.Angles</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Feedback.Velocities</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Feedback.Status</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Feedback.FaultCode</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Feedback.Counter</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Feedback.Clock</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Feedback.SequenceEcho</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Feedback.SequenceGaps</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Feedback.Enabled</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Feedback.Brakes</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Feedback.StoppedWhy</Reference>
    </References>
  </UAObject>
  <UAVariable NodeId="ns=1;s=EmmaArm.Feedback.Angles" BrowseName="1:Angles" ParentNodeId="ns=1;s=EmmaArm.Feedback" ValueRank="0" DataType="Double">
    <DisplayName>Angles</DisplayName>
    <Description>The 20 measured joint angles (encoders).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Feedback</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Feedback.Angles.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Feedback.Angles.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Feedback.Angles.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Feedback.Angles" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Feedback.Angles</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Feedback.Angles.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Feedback.Angles" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Feedback.Angles</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Feedback.Velocities" BrowseName="1:Velocities" ParentNodeId="ns=1;s=EmmaArm.Feedback" ValueRank="0" DataType="Double">
    <DisplayName>Velocities</DisplayName>
    <Description>The 20 measured joint velocities.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Feedback</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Feedback.Velocities.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Feedback.Velocities.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Feedback.Velocities.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Feedback.Velocities" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Feedback.Velocities</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Feedback.Velocities.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Feedback.Velocities" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Feedback.Velocities</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Feedback.Status" BrowseName="1:Status" ParentNodeId="ns=1;s=EmmaArm.Feedback" ValueRank="0" DataType="UInt16">
    <DisplayName>Status</DisplayName>
    <Description>Each drive's status word: 0x01 enabled, 0x02 moving, 0x04 brake engaged, 0x08 faulted, 0x10 stopping by itself, 0x20 e-stop.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Feedback</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Feedback.FaultCode" BrowseName="1:FaultCode" ParentNodeId="ns=1;s=EmmaArm.Feedback" ValueRank="0" DataType="UInt16">
    <DisplayName>FaultCode</DisplayName>
    <Description>Each drive's fault word: 0 none, 1 drive fault, 2 over-torque (jammed), 3 enabled with a setpoint far from the measured angle.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Feedback</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Feedback.Counter" BrowseName="1:Counter" ParentNodeId="ns=1;s=EmmaArm.Feedback" DataType="UInt32">
    <DisplayName>Counter</DisplayName>
    <Description>The drive controller's heartbeat: its cycle counter, advancing at least every 10 ms. The station declares the link lost when it stops.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Feedback</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Feedback.Clock" BrowseName="1:Clock" ParentNodeId="ns=1;s=EmmaArm.Feedback" DataType="Double">
    <DisplayName>Clock</DisplayName>
    <Description>The drive controller's own clock since it started.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Feedback</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Feedback.Clock.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Feedback.Clock.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Feedback.Clock" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Feedback.Clock</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Feedback.SequenceEcho" BrowseName="1:SequenceEcho" ParentNodeId="ns=1;s=EmmaArm.Feedback" DataType="UInt32">
    <DisplayName>SequenceEcho</DisplayName>
    <Description>The Sequence of the last setpoint applied.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Feedback</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Feedback.SequenceGaps" BrowseName="1:SequenceGaps" ParentNodeId="ns=1;s=EmmaArm.Feedback" DataType="UInt32">
    <DisplayName>SequenceGaps</DisplayName>
    <Description>Setpoints found missing in the sequence since the drive controller started.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Feedback</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Feedback.Enabled" BrowseName="1:Enabled" ParentNodeId="ns=1;s=EmmaArm.Feedback" DataType="Boolean">
    <DisplayName>Enabled</DisplayName>
    <Description>The drives follow their setpoints.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Feedback</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Feedback.Brakes" BrowseName="1:Brakes" ParentNodeId="ns=1;s=EmmaArm.Feedback" DataType="Boolean">
    <DisplayName>Brakes</DisplayName>
    <Description>A holding brake is engaged.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Feedback</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Feedback.StoppedWhy" BrowseName="1:StoppedWhy" ParentNodeId="ns=1;s=EmmaArm.Feedback" DataType="String">
    <DisplayName>StoppedWhy</DisplayName>
    <Description>Why the drive controller stopped the arm by itself (its watchdog), or empty.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Feedback</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAObject NodeId="ns=1;s=EmmaArm.Simulation" BrowseName="1:Simulation" ParentNodeId="ns=1;s=EmmaArm">
    <DisplayName>Simulation</DisplayName>
    <Description>Simulation</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Simulation.EStopSeenAt</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Simulation.WatchdogMs</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Simulation.InjectDriveFault</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Simulation.FreezeEncoder</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Simulation.Jam</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Simulation.Release</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Simulation.StallLink</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Simulation.Restart</Reference>
    </References>
  </UAObject>
  <UAVariable NodeId="ns=1;s=EmmaArm.Simulation.EStopSeenAt" BrowseName="1:EStopSeenAt" ParentNodeId="ns=1;s=EmmaArm.Simulation" DataType="Double">
    <DisplayName>EStopSeenAt</DisplayName>
    <Description>When the simulator first saw Setpoints.EStop set (CLOCK_MONOTONIC of its machine), or 0: for measuring the e-stop's way to the drives.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Simulation</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Simulation.EStopSeenAt.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Simulation.EStopSeenAt.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Simulation.EStopSeenAt" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Simulation.EStopSeenAt</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Simulation.WatchdogMs" BrowseName="1:WatchdogMs" ParentNodeId="ns=1;s=EmmaArm.Simulation" DataType="Double">
    <DisplayName>WatchdogMs</DisplayName>
    <Description>The simulator's watchdog: no fresh setpoint for this long stops the arm.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Simulation</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Simulation.WatchdogMs.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Simulation.WatchdogMs.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Simulation.WatchdogMs" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Simulation.WatchdogMs</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAObject NodeId="ns=1;s=EmmaArm.Joints" BrowseName="1:Joints" ParentNodeId="ns=1;s=EmmaArm">
    <DisplayName>Joints</DisplayName>
    <Description>Joints</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.mast_roll</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.stage1_pitch</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.stage2_pitch</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.stage3_pitch</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c1_pitch</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c1_yaw</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c2_pitch</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c2_yaw</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c3_pitch</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c3_yaw</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c1_pitch</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c1_yaw</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c2_pitch</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c2_yaw</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c3_pitch</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c3_yaw</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.wrist_roll</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.wrist_pitch</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.jaw_left</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.jaw_right</Reference>
    </References>
  </UAObject>
  <UAObject NodeId="ns=1;s=EmmaArm.Joints.mast_roll" BrowseName="1:mast_roll" ParentNodeId="ns=1;s=EmmaArm.Joints">
    <DisplayName>mast_roll</DisplayName>
    <Description>mast_roll</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.mast_roll.Setpoint</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.mast_roll.Measured</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.mast_roll.Status</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.mast_roll.FaultCode</Reference>
    </References>
  </UAObject>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.mast_roll.Setpoint" BrowseName="1:Setpoint" ParentNodeId="ns=1;s=EmmaArm.Joints.mast_roll" DataType="Double">
    <DisplayName>Setpoint</DisplayName>
    <Description>mast_roll: the commanded angle (a copy of Setpoints.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.mast_roll</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.mast_roll.Setpoint.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.mast_roll.Setpoint.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.mast_roll.Setpoint.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.mast_roll.Setpoint" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.mast_roll.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.mast_roll.Setpoint.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.mast_roll.Setpoint" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.mast_roll.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.mast_roll.Measured" BrowseName="1:Measured" ParentNodeId="ns=1;s=EmmaArm.Joints.mast_roll" DataType="Double">
    <DisplayName>Measured</DisplayName>
    <Description>mast_roll: the measured angle (a copy of Feedback.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.mast_roll</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.mast_roll.Measured.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.mast_roll.Measured.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.mast_roll.Measured.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.mast_roll.Measured" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.mast_roll.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.mast_roll.Measured.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.mast_roll.Measured" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.mast_roll.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.mast_roll.Status" BrowseName="1:Status" ParentNodeId="ns=1;s=EmmaArm.Joints.mast_roll" DataType="UInt16">
    <DisplayName>Status</DisplayName>
    <Description>mast_roll: the drive's status word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.mast_roll</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.mast_roll.FaultCode" BrowseName="1:FaultCode" ParentNodeId="ns=1;s=EmmaArm.Joints.mast_roll" DataType="UInt16">
    <DisplayName>FaultCode</DisplayName>
    <Description>mast_roll: the drive's fault word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.mast_roll</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAObject NodeId="ns=1;s=EmmaArm.Joints.stage1_pitch" BrowseName="1:stage1_pitch" ParentNodeId="ns=1;s=EmmaArm.Joints">
    <DisplayName>stage1_pitch</DisplayName>
    <Description>stage1_pitch</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.stage1_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.stage1_pitch.Measured</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.stage1_pitch.Status</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.stage1_pitch.FaultCode</Reference>
    </References>
  </UAObject>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.stage1_pitch.Setpoint" BrowseName="1:Setpoint" ParentNodeId="ns=1;s=EmmaArm.Joints.stage1_pitch" DataType="Double">
    <DisplayName>Setpoint</DisplayName>
    <Description>stage1_pitch: the commanded angle (a copy of Setpoints.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.stage1_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.stage1_pitch.Setpoint.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.stage1_pitch.Setpoint.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.stage1_pitch.Setpoint.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.stage1_pitch.Setpoint" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.stage1_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.stage1_pitch.Setpoint.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.stage1_pitch.Setpoint" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.stage1_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.stage1_pitch.Measured" BrowseName="1:Measured" ParentNodeId="ns=1;s=EmmaArm.Joints.stage1_pitch" DataType="Double">
    <DisplayName>Measured</DisplayName>
    <Description>stage1_pitch: the measured angle (a copy of Feedback.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.stage1_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.stage1_pitch.Measured.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.stage1_pitch.Measured.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.stage1_pitch.Measured.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.stage1_pitch.Measured" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.stage1_pitch.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.stage1_pitch.Measured.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.stage1_pitch.Measured" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.stage1_pitch.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.stage1_pitch.Status" BrowseName="1:Status" ParentNodeId="ns=1;s=EmmaArm.Joints.stage1_pitch" DataType="UInt16">
    <DisplayName>Status</DisplayName>
    <Description>stage1_pitch: the drive's status word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.stage1_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.stage1_pitch.FaultCode" BrowseName="1:FaultCode" ParentNodeId="ns=1;s=EmmaArm.Joints.stage1_pitch" DataType="UInt16">
    <DisplayName>FaultCode</DisplayName>
    <Description>stage1_pitch: the drive's fault word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.stage1_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAObject NodeId="ns=1;s=EmmaArm.Joints.stage2_pitch" BrowseName="1:stage2_pitch" ParentNodeId="ns=1;s=EmmaArm.Joints">
    <DisplayName>stage2_pitch</DisplayName>
    <Description>stage2_pitch</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.stage2_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.stage2_pitch.Measured</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.stage2_pitch.Status</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.stage2_pitch.FaultCode</Reference>
    </References>
  </UAObject>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.stage2_pitch.Setpoint" BrowseName="1:Setpoint" ParentNodeId="ns=1;s=EmmaArm.Joints.stage2_pitch" DataType="Double">
    <DisplayName>Setpoint</DisplayName>
    <Description>stage2_pitch: the commanded angle (a copy of Setpoints.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.stage2_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.stage2_pitch.Setpoint.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.stage2_pitch.Setpoint.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.stage2_pitch.Setpoint.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.stage2_pitch.Setpoint" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.stage2_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.stage2_pitch.Setpoint.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.stage2_pitch.Setpoint" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.stage2_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.stage2_pitch.Measured" BrowseName="1:Measured" ParentNodeId="ns=1;s=EmmaArm.Joints.stage2_pitch" DataType="Double">
    <DisplayName>Measured</DisplayName>
    <Description>stage2_pitch: the measured angle (a copy of Feedback.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.stage2_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.stage2_pitch.Measured.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.stage2_pitch.Measured.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.stage2_pitch.Measured.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.stage2_pitch.Measured" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.stage2_pitch.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.stage2_pitch.Measured.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.stage2_pitch.Measured" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.stage2_pitch.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.stage2_pitch.Status" BrowseName="1:Status" ParentNodeId="ns=1;s=EmmaArm.Joints.stage2_pitch" DataType="UInt16">
    <DisplayName>Status</DisplayName>
    <Description>stage2_pitch: the drive's status word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.stage2_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.stage2_pitch.FaultCode" BrowseName="1:FaultCode" ParentNodeId="ns=1;s=EmmaArm.Joints.stage2_pitch" DataType="UInt16">
    <DisplayName>FaultCode</DisplayName>
    <Description>stage2_pitch: the drive's fault word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.stage2_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAObject NodeId="ns=1;s=EmmaArm.Joints.stage3_pitch" BrowseName="1:stage3_pitch" ParentNodeId="ns=1;s=EmmaArm.Joints">
    <DisplayName>stage3_pitch</DisplayName>
    <Description>stage3_pitch</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.stage3_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.stage3_pitch.Measured</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.stage3_pitch.Status</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.stage3_pitch.FaultCode</Reference>
    </References>
  </UAObject>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.stage3_pitch.Setpoint" BrowseName="1:Setpoint" ParentNodeId="ns=1;s=EmmaArm.Joints.stage3_pitch" DataType="Double">
    <DisplayName>Setpoint</DisplayName>
    <Description>stage3_pitch: the commanded angle (a copy of Setpoints.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.stage3_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.stage3_pitch.Setpoint.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.stage3_pitch.Setpoint.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.stage3_pitch.Setpoint.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.stage3_pitch.Setpoint" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.stage3_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.stage3_pitch.Setpoint.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.stage3_pitch.Setpoint" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.stage3_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.stage3_pitch.Measured" BrowseName="1:Measured" ParentNodeId="ns=1;s=EmmaArm.Joints.stage3_pitch" DataType="Double">
    <DisplayName>Measured</DisplayName>
    <Description>stage3_pitch: the measured angle (a copy of Feedback.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.stage3_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.stage3_pitch.Measured.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.stage3_pitch.Measured.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.stage3_pitch.Measured.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.stage3_pitch.Measured" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.stage3_pitch.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.stage3_pitch.Measured.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.stage3_pitch.Measured" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.stage3_pitch.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.stage3_pitch.Status" BrowseName="1:Status" ParentNodeId="ns=1;s=EmmaArm.Joints.stage3_pitch" DataType="UInt16">
    <DisplayName>Status</DisplayName>
    <Description>stage3_pitch: the drive's status word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.stage3_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.stage3_pitch.FaultCode" BrowseName="1:FaultCode" ParentNodeId="ns=1;s=EmmaArm.Joints.stage3_pitch" DataType="UInt16">
    <DisplayName>FaultCode</DisplayName>
    <Description>stage3_pitch: the drive's fault word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.stage3_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAObject NodeId="ns=1;s=EmmaArm.Joints.s4c1_pitch" BrowseName="1:s4c1_pitch" ParentNodeId="ns=1;s=EmmaArm.Joints">
    <DisplayName>s4c1_pitch</DisplayName>
    <Description>s4c1_pitch</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c1_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c1_pitch.Measured</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c1_pitch.Status</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c1_pitch.FaultCode</Reference>
    </References>
  </UAObject>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c1_pitch.Setpoint" BrowseName="1:Setpoint" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c1_pitch" DataType="Double">
    <DisplayName>Setpoint</DisplayName>
    <Description>s4c1_pitch: the commanded angle (a copy of Setpoints.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s4c1_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s4c1_pitch.Setpoint.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s4c1_pitch.Setpoint.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c1_pitch.Setpoint.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c1_pitch.Setpoint" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s4c1_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c1_pitch.Setpoint.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c1_pitch.Setpoint" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s4c1_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c1_pitch.Measured" BrowseName="1:Measured" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c1_pitch" DataType="Double">
    <DisplayName>Measured</DisplayName>
    <Description>s4c1_pitch: the measured angle (a copy of Feedback.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s4c1_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s4c1_pitch.Measured.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s4c1_pitch.Measured.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c1_pitch.Measured.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c1_pitch.Measured" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s4c1_pitch.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c1_pitch.Measured.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c1_pitch.Measured" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s4c1_pitch.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c1_pitch.Status" BrowseName="1:Status" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c1_pitch" DataType="UInt16">
    <DisplayName>Status</DisplayName>
    <Description>s4c1_pitch: the drive's status word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s4c1_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c1_pitch.FaultCode" BrowseName="1:FaultCode" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c1_pitch" DataType="UInt16">
    <DisplayName>FaultCode</DisplayName>
    <Description>s4c1_pitch: the drive's fault word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s4c1_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAObject NodeId="ns=1;s=EmmaArm.Joints.s4c1_yaw" BrowseName="1:s4c1_yaw" ParentNodeId="ns=1;s=EmmaArm.Joints">
    <DisplayName>s4c1_yaw</DisplayName>
    <Description>s4c1_yaw</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c1_yaw.Setpoint</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c1_yaw.Measured</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c1_yaw.Status</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c1_yaw.FaultCode</Reference>
    </References>
  </UAObject>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c1_yaw.Setpoint" BrowseName="1:Setpoint" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c1_yaw" DataType="Double">
    <DisplayName>Setpoint</DisplayName>
    <Description>s4c1_yaw: the commanded angle (a copy of Setpoints.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s4c1_yaw</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s4c1_yaw.Setpoint.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s4c1_yaw.Setpoint.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c1_yaw.Setpoint.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c1_yaw.Setpoint" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s4c1_yaw.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c1_yaw.Setpoint.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c1_yaw.Setpoint" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s4c1_yaw.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c1_yaw.Measured" BrowseName="1:Measured" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c1_yaw" DataType="Double">
    <DisplayName>Measured</DisplayName>
    <Description>s4c1_yaw: the measured angle (a copy of Feedback.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s4c1_yaw</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s4c1_yaw.Measured.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s4c1_yaw.Measured.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c1_yaw.Measured.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c1_yaw.Measured" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s4c1_yaw.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c1_yaw.Measured.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c1_yaw.Measured" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s4c1_yaw.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c1_yaw.Status" BrowseName="1:Status" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c1_yaw" DataType="UInt16">
    <DisplayName>Status</DisplayName>
    <Description>s4c1_yaw: the drive's status word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s4c1_yaw</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c1_yaw.FaultCode" BrowseName="1:FaultCode" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c1_yaw" DataType="UInt16">
    <DisplayName>FaultCode</DisplayName>
    <Description>s4c1_yaw: the drive's fault word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s4c1_yaw</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAObject NodeId="ns=1;s=EmmaArm.Joints.s4c2_pitch" BrowseName="1:s4c2_pitch" ParentNodeId="ns=1;s=EmmaArm.Joints">
    <DisplayName>s4c2_pitch</DisplayName>
    <Description>s4c2_pitch</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c2_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c2_pitch.Measured</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c2_pitch.Status</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c2_pitch.FaultCode</Reference>
    </References>
  </UAObject>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c2_pitch.Setpoint" BrowseName="1:Setpoint" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c2_pitch" DataType="Double">
    <DisplayName>Setpoint</DisplayName>
    <Description>s4c2_pitch: the commanded angle (a copy of Setpoints.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s4c2_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s4c2_pitch.Setpoint.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s4c2_pitch.Setpoint.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c2_pitch.Setpoint.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c2_pitch.Setpoint" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s4c2_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c2_pitch.Setpoint.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c2_pitch.Setpoint" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s4c2_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c2_pitch.Measured" BrowseName="1:Measured" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c2_pitch" DataType="Double">
    <DisplayName>Measured</DisplayName>
    <Description>s4c2_pitch: the measured angle (a copy of Feedback.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s4c2_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s4c2_pitch.Measured.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s4c2_pitch.Measured.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c2_pitch.Measured.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c2_pitch.Measured" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s4c2_pitch.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c2_pitch.Measured.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c2_pitch.Measured" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s4c2_pitch.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c2_pitch.Status" BrowseName="1:Status" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c2_pitch" DataType="UInt16">
    <DisplayName>Status</DisplayName>
    <Description>s4c2_pitch: the drive's status word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s4c2_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c2_pitch.FaultCode" BrowseName="1:FaultCode" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c2_pitch" DataType="UInt16">
    <DisplayName>FaultCode</DisplayName>
    <Description>s4c2_pitch: the drive's fault word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s4c2_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAObject NodeId="ns=1;s=EmmaArm.Joints.s4c2_yaw" BrowseName="1:s4c2_yaw" ParentNodeId="ns=1;s=EmmaArm.Joints">
    <DisplayName>s4c2_yaw</DisplayName>
    <Description>s4c2_yaw</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c2_yaw.Setpoint</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c2_yaw.Measured</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c2_yaw.Status</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c2_yaw.FaultCode</Reference>
    </References>
  </UAObject>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c2_yaw.Setpoint" BrowseName="1:Setpoint" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c2_yaw" DataType="Double">
    <DisplayName>Setpoint</DisplayName>
    <Description>s4c2_yaw: the commanded angle (a copy of Setpoints.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s4c2_yaw</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s4c2_yaw.Setpoint.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s4c2_yaw.Setpoint.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c2_yaw.Setpoint.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c2_yaw.Setpoint" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s4c2_yaw.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c2_yaw.Setpoint.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c2_yaw.Setpoint" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s4c2_yaw.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c2_yaw.Measured" BrowseName="1:Measured" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c2_yaw" DataType="Double">
    <DisplayName>Measured</DisplayName>
    <Description>s4c2_yaw: the measured angle (a copy of Feedback.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s4c2_yaw</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s4c2_yaw.Measured.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s4c2_yaw.Measured.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c2_yaw.Measured.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c2_yaw.Measured" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s4c2_yaw.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c2_yaw.Measured.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c2_yaw.Measured" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s4c2_yaw.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c2_yaw.Status" BrowseName="1:Status" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c2_yaw" DataType="UInt16">
    <DisplayName>Status</DisplayName>
    <Description>s4c2_yaw: the drive's status word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s4c2_yaw</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c2_yaw.FaultCode" BrowseName="1:FaultCode" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c2_yaw" DataType="UInt16">
    <DisplayName>FaultCode</DisplayName>
    <Description>s4c2_yaw: the drive's fault word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s4c2_yaw</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAObject NodeId="ns=1;s=EmmaArm.Joints.s4c3_pitch" BrowseName="1:s4c3_pitch" ParentNodeId="ns=1;s=EmmaArm.Joints">
    <DisplayName>s4c3_pitch</DisplayName>
    <Description>s4c3_pitch</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c3_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c3_pitch.Measured</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c3_pitch.Status</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c3_pitch.FaultCode</Reference>
    </References>
  </UAObject>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c3_pitch.Setpoint" BrowseName="1:Setpoint" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c3_pitch" DataType="Double">
    <DisplayName>Setpoint</DisplayName>
    <Description>s4c3_pitch: the commanded angle (a copy of Setpoints.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s4c3_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s4c3_pitch.Setpoint.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s4c3_pitch.Setpoint.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c3_pitch.Setpoint.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c3_pitch.Setpoint" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s4c3_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c3_pitch.Setpoint.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c3_pitch.Setpoint" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s4c3_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c3_pitch.Measured" BrowseName="1:Measured" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c3_pitch" DataType="Double">
    <DisplayName>Measured</DisplayName>
    <Description>s4c3_pitch: the measured angle (a copy of Feedback.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s4c3_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s4c3_pitch.Measured.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s4c3_pitch.Measured.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c3_pitch.Measured.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c3_pitch.Measured" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s4c3_pitch.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c3_pitch.Measured.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c3_pitch.Measured" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s4c3_pitch.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c3_pitch.Status" BrowseName="1:Status" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c3_pitch" DataType="UInt16">
    <DisplayName>Status</DisplayName>
    <Description>s4c3_pitch: the drive's status word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s4c3_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c3_pitch.FaultCode" BrowseName="1:FaultCode" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c3_pitch" DataType="UInt16">
    <DisplayName>FaultCode</DisplayName>
    <Description>s4c3_pitch: the drive's fault word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s4c3_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAObject NodeId="ns=1;s=EmmaArm.Joints.s4c3_yaw" BrowseName="1:s4c3_yaw" ParentNodeId="ns=1;s=EmmaArm.Joints">
    <DisplayName>s4c3_yaw</DisplayName>
    <Description>s4c3_yaw</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c3_yaw.Setpoint</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c3_yaw.Measured</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c3_yaw.Status</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s4c3_yaw.FaultCode</Reference>
    </References>
  </UAObject>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c3_yaw.Setpoint" BrowseName="1:Setpoint" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c3_yaw" DataType="Double">
    <DisplayName>Setpoint</DisplayName>
    <Description>s4c3_yaw: the commanded angle (a copy of Setpoints.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s4c3_yaw</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s4c3_yaw.Setpoint.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s4c3_yaw.Setpoint.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c3_yaw.Setpoint.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c3_yaw.Setpoint" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s4c3_yaw.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c3_yaw.Setpoint.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c3_yaw.Setpoint" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s4c3_yaw.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c3_yaw.Measured" BrowseName="1:Measured" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c3_yaw" DataType="Double">
    <DisplayName>Measured</DisplayName>
    <Description>s4c3_yaw: the measured angle (a copy of Feedback.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s4c3_yaw</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s4c3_yaw.Measured.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s4c3_yaw.Measured.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c3_yaw.Measured.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c3_yaw.Measured" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s4c3_yaw.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c3_yaw.Measured.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c3_yaw.Measured" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s4c3_yaw.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c3_yaw.Status" BrowseName="1:Status" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c3_yaw" DataType="UInt16">
    <DisplayName>Status</DisplayName>
    <Description>s4c3_yaw: the drive's status word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s4c3_yaw</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s4c3_yaw.FaultCode" BrowseName="1:FaultCode" ParentNodeId="ns=1;s=EmmaArm.Joints.s4c3_yaw" DataType="UInt16">
    <DisplayName>FaultCode</DisplayName>
    <Description>s4c3_yaw: the drive's fault word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s4c3_yaw</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAObject NodeId="ns=1;s=EmmaArm.Joints.s5c1_pitch" BrowseName="1:s5c1_pitch" ParentNodeId="ns=1;s=EmmaArm.Joints">
    <DisplayName>s5c1_pitch</DisplayName>
    <Description>s5c1_pitch</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c1_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c1_pitch.Measured</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c1_pitch.Status</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c1_pitch.FaultCode</Reference>
    </References>
  </UAObject>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c1_pitch.Setpoint" BrowseName="1:Setpoint" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c1_pitch" DataType="Double">
    <DisplayName>Setpoint</DisplayName>
    <Description>s5c1_pitch: the commanded angle (a copy of Setpoints.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s5c1_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s5c1_pitch.Setpoint.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s5c1_pitch.Setpoint.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c1_pitch.Setpoint.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c1_pitch.Setpoint" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s5c1_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c1_pitch.Setpoint.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c1_pitch.Setpoint" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s5c1_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c1_pitch.Measured" BrowseName="1:Measured" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c1_pitch" DataType="Double">
    <DisplayName>Measured</DisplayName>
    <Description>s5c1_pitch: the measured angle (a copy of Feedback.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s5c1_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s5c1_pitch.Measured.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s5c1_pitch.Measured.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c1_pitch.Measured.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c1_pitch.Measured" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s5c1_pitch.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c1_pitch.Measured.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c1_pitch.Measured" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s5c1_pitch.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c1_pitch.Status" BrowseName="1:Status" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c1_pitch" DataType="UInt16">
    <DisplayName>Status</DisplayName>
    <Description>s5c1_pitch: the drive's status word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s5c1_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c1_pitch.FaultCode" BrowseName="1:FaultCode" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c1_pitch" DataType="UInt16">
    <DisplayName>FaultCode</DisplayName>
    <Description>s5c1_pitch: the drive's fault word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s5c1_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAObject NodeId="ns=1;s=EmmaArm.Joints.s5c1_yaw" BrowseName="1:s5c1_yaw" ParentNodeId="ns=1;s=EmmaArm.Joints">
    <DisplayName>s5c1_yaw</DisplayName>
    <Description>s5c1_yaw</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c1_yaw.Setpoint</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c1_yaw.Measured</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c1_yaw.Status</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c1_yaw.FaultCode</Reference>
    </References>
  </UAObject>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c1_yaw.Setpoint" BrowseName="1:Setpoint" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c1_yaw" DataType="Double">
    <DisplayName>Setpoint</DisplayName>
    <Description>s5c1_yaw: the commanded angle (a copy of Setpoints.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s5c1_yaw</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s5c1_yaw.Setpoint.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s5c1_yaw.Setpoint.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c1_yaw.Setpoint.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c1_yaw.Setpoint" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s5c1_yaw.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c1_yaw.Setpoint.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c1_yaw.Setpoint" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s5c1_yaw.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c1_yaw.Measured" BrowseName="1:Measured" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c1_yaw" DataType="Double">
    <DisplayName>Measured</DisplayName>
    <Description>s5c1_yaw: the measured angle (a copy of Feedback.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s5c1_yaw</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s5c1_yaw.Measured.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s5c1_yaw.Measured.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c1_yaw.Measured.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c1_yaw.Measured" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s5c1_yaw.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c1_yaw.Measured.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c1_yaw.Measured" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s5c1_yaw.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c1_yaw.Status" BrowseName="1:Status" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c1_yaw" DataType="UInt16">
    <DisplayName>Status</DisplayName>
    <Description>s5c1_yaw: the drive's status word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s5c1_yaw</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c1_yaw.FaultCode" BrowseName="1:FaultCode" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c1_yaw" DataType="UInt16">
    <DisplayName>FaultCode</DisplayName>
    <Description>s5c1_yaw: the drive's fault word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s5c1_yaw</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAObject NodeId="ns=1;s=EmmaArm.Joints.s5c2_pitch" BrowseName="1:s5c2_pitch" ParentNodeId="ns=1;s=EmmaArm.Joints">
    <DisplayName>s5c2_pitch</DisplayName>
    <Description>s5c2_pitch</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c2_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c2_pitch.Measured</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c2_pitch.Status</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c2_pitch.FaultCode</Reference>
    </References>
  </UAObject>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c2_pitch.Setpoint" BrowseName="1:Setpoint" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c2_pitch" DataType="Double">
    <DisplayName>Setpoint</DisplayName>
    <Description>s5c2_pitch: the commanded angle (a copy of Setpoints.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s5c2_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s5c2_pitch.Setpoint.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s5c2_pitch.Setpoint.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c2_pitch.Setpoint.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c2_pitch.Setpoint" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s5c2_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c2_pitch.Setpoint.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c2_pitch.Setpoint" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s5c2_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c2_pitch.Measured" BrowseName="1:Measured" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c2_pitch" DataType="Double">
    <DisplayName>Measured</DisplayName>
    <Description>s5c2_pitch: the measured angle (a copy of Feedback.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s5c2_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s5c2_pitch.Measured.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s5c2_pitch.Measured.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c2_pitch.Measured.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c2_pitch.Measured" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s5c2_pitch.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c2_pitch.Measured.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c2_pitch.Measured" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s5c2_pitch.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c2_pitch.Status" BrowseName="1:Status" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c2_pitch" DataType="UInt16">
    <DisplayName>Status</DisplayName>
    <Description>s5c2_pitch: the drive's status word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s5c2_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c2_pitch.FaultCode" BrowseName="1:FaultCode" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c2_pitch" DataType="UInt16">
    <DisplayName>FaultCode</DisplayName>
    <Description>s5c2_pitch: the drive's fault word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s5c2_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAObject NodeId="ns=1;s=EmmaArm.Joints.s5c2_yaw" BrowseName="1:s5c2_yaw" ParentNodeId="ns=1;s=EmmaArm.Joints">
    <DisplayName>s5c2_yaw</DisplayName>
    <Description>s5c2_yaw</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c2_yaw.Setpoint</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c2_yaw.Measured</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c2_yaw.Status</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c2_yaw.FaultCode</Reference>
    </References>
  </UAObject>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c2_yaw.Setpoint" BrowseName="1:Setpoint" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c2_yaw" DataType="Double">
    <DisplayName>Setpoint</DisplayName>
    <Description>s5c2_yaw: the commanded angle (a copy of Setpoints.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s5c2_yaw</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s5c2_yaw.Setpoint.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s5c2_yaw.Setpoint.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c2_yaw.Setpoint.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c2_yaw.Setpoint" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s5c2_yaw.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c2_yaw.Setpoint.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c2_yaw.Setpoint" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s5c2_yaw.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c2_yaw.Measured" BrowseName="1:Measured" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c2_yaw" DataType="Double">
    <DisplayName>Measured</DisplayName>
    <Description>s5c2_yaw: the measured angle (a copy of Feedback.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s5c2_yaw</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s5c2_yaw.Measured.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s5c2_yaw.Measured.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c2_yaw.Measured.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c2_yaw.Measured" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s5c2_yaw.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c2_yaw.Measured.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c2_yaw.Measured" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s5c2_yaw.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c2_yaw.Status" BrowseName="1:Status" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c2_yaw" DataType="UInt16">
    <DisplayName>Status</DisplayName>
    <Description>s5c2_yaw: the drive's status word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s5c2_yaw</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c2_yaw.FaultCode" BrowseName="1:FaultCode" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c2_yaw" DataType="UInt16">
    <DisplayName>FaultCode</DisplayName>
    <Description>s5c2_yaw: the drive's fault word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s5c2_yaw</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAObject NodeId="ns=1;s=EmmaArm.Joints.s5c3_pitch" BrowseName="1:s5c3_pitch" ParentNodeId="ns=1;s=EmmaArm.Joints">
    <DisplayName>s5c3_pitch</DisplayName>
    <Description>s5c3_pitch</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c3_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c3_pitch.Measured</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c3_pitch.Status</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c3_pitch.FaultCode</Reference>
    </References>
  </UAObject>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c3_pitch.Setpoint" BrowseName="1:Setpoint" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c3_pitch" DataType="Double">
    <DisplayName>Setpoint</DisplayName>
    <Description>s5c3_pitch: the commanded angle (a copy of Setpoints.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s5c3_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s5c3_pitch.Setpoint.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s5c3_pitch.Setpoint.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c3_pitch.Setpoint.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c3_pitch.Setpoint" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s5c3_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c3_pitch.Setpoint.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c3_pitch.Setpoint" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s5c3_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c3_pitch.Measured" BrowseName="1:Measured" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c3_pitch" DataType="Double">
    <DisplayName>Measured</DisplayName>
    <Description>s5c3_pitch: the measured angle (a copy of Feedback.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s5c3_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s5c3_pitch.Measured.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s5c3_pitch.Measured.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c3_pitch.Measured.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c3_pitch.Measured" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s5c3_pitch.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c3_pitch.Measured.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c3_pitch.Measured" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s5c3_pitch.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c3_pitch.Status" BrowseName="1:Status" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c3_pitch" DataType="UInt16">
    <DisplayName>Status</DisplayName>
    <Description>s5c3_pitch: the drive's status word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s5c3_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c3_pitch.FaultCode" BrowseName="1:FaultCode" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c3_pitch" DataType="UInt16">
    <DisplayName>FaultCode</DisplayName>
    <Description>s5c3_pitch: the drive's fault word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s5c3_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAObject NodeId="ns=1;s=EmmaArm.Joints.s5c3_yaw" BrowseName="1:s5c3_yaw" ParentNodeId="ns=1;s=EmmaArm.Joints">
    <DisplayName>s5c3_yaw</DisplayName>
    <Description>s5c3_yaw</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c3_yaw.Setpoint</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c3_yaw.Measured</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c3_yaw.Status</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.s5c3_yaw.FaultCode</Reference>
    </References>
  </UAObject>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c3_yaw.Setpoint" BrowseName="1:Setpoint" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c3_yaw" DataType="Double">
    <DisplayName>Setpoint</DisplayName>
    <Description>s5c3_yaw: the commanded angle (a copy of Setpoints.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s5c3_yaw</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s5c3_yaw.Setpoint.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s5c3_yaw.Setpoint.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c3_yaw.Setpoint.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c3_yaw.Setpoint" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s5c3_yaw.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c3_yaw.Setpoint.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c3_yaw.Setpoint" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s5c3_yaw.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c3_yaw.Measured" BrowseName="1:Measured" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c3_yaw" DataType="Double">
    <DisplayName>Measured</DisplayName>
    <Description>s5c3_yaw: the measured angle (a copy of Feedback.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s5c3_yaw</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s5c3_yaw.Measured.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.s5c3_yaw.Measured.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c3_yaw.Measured.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c3_yaw.Measured" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s5c3_yaw.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c3_yaw.Measured.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c3_yaw.Measured" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.s5c3_yaw.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c3_yaw.Status" BrowseName="1:Status" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c3_yaw" DataType="UInt16">
    <DisplayName>Status</DisplayName>
    <Description>s5c3_yaw: the drive's status word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s5c3_yaw</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.s5c3_yaw.FaultCode" BrowseName="1:FaultCode" ParentNodeId="ns=1;s=EmmaArm.Joints.s5c3_yaw" DataType="UInt16">
    <DisplayName>FaultCode</DisplayName>
    <Description>s5c3_yaw: the drive's fault word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.s5c3_yaw</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAObject NodeId="ns=1;s=EmmaArm.Joints.wrist_roll" BrowseName="1:wrist_roll" ParentNodeId="ns=1;s=EmmaArm.Joints">
    <DisplayName>wrist_roll</DisplayName>
    <Description>wrist_roll</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.wrist_roll.Setpoint</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.wrist_roll.Measured</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.wrist_roll.Status</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.wrist_roll.FaultCode</Reference>
    </References>
  </UAObject>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.wrist_roll.Setpoint" BrowseName="1:Setpoint" ParentNodeId="ns=1;s=EmmaArm.Joints.wrist_roll" DataType="Double">
    <DisplayName>Setpoint</DisplayName>
    <Description>wrist_roll: the commanded angle (a copy of Setpoints.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.wrist_roll</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.wrist_roll.Setpoint.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.wrist_roll.Setpoint.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.wrist_roll.Setpoint.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.wrist_roll.Setpoint" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.wrist_roll.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.wrist_roll.Setpoint.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.wrist_roll.Setpoint" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.wrist_roll.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.wrist_roll.Measured" BrowseName="1:Measured" ParentNodeId="ns=1;s=EmmaArm.Joints.wrist_roll" DataType="Double">
    <DisplayName>Measured</DisplayName>
    <Description>wrist_roll: the measured angle (a copy of Feedback.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.wrist_roll</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.wrist_roll.Measured.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.wrist_roll.Measured.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.wrist_roll.Measured.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.wrist_roll.Measured" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.wrist_roll.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.wrist_roll.Measured.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.wrist_roll.Measured" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.wrist_roll.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.wrist_roll.Status" BrowseName="1:Status" ParentNodeId="ns=1;s=EmmaArm.Joints.wrist_roll" DataType="UInt16">
    <DisplayName>Status</DisplayName>
    <Description>wrist_roll: the drive's status word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.wrist_roll</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.wrist_roll.FaultCode" BrowseName="1:FaultCode" ParentNodeId="ns=1;s=EmmaArm.Joints.wrist_roll" DataType="UInt16">
    <DisplayName>FaultCode</DisplayName>
    <Description>wrist_roll: the drive's fault word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.wrist_roll</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAObject NodeId="ns=1;s=EmmaArm.Joints.wrist_pitch" BrowseName="1:wrist_pitch" ParentNodeId="ns=1;s=EmmaArm.Joints">
    <DisplayName>wrist_pitch</DisplayName>
    <Description>wrist_pitch</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.wrist_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.wrist_pitch.Measured</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.wrist_pitch.Status</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.wrist_pitch.FaultCode</Reference>
    </References>
  </UAObject>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.wrist_pitch.Setpoint" BrowseName="1:Setpoint" ParentNodeId="ns=1;s=EmmaArm.Joints.wrist_pitch" DataType="Double">
    <DisplayName>Setpoint</DisplayName>
    <Description>wrist_pitch: the commanded angle (a copy of Setpoints.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.wrist_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.wrist_pitch.Setpoint.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.wrist_pitch.Setpoint.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.wrist_pitch.Setpoint.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.wrist_pitch.Setpoint" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.wrist_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.wrist_pitch.Setpoint.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.wrist_pitch.Setpoint" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.wrist_pitch.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.wrist_pitch.Measured" BrowseName="1:Measured" ParentNodeId="ns=1;s=EmmaArm.Joints.wrist_pitch" DataType="Double">
    <DisplayName>Measured</DisplayName>
    <Description>wrist_pitch: the measured angle (a copy of Feedback.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.wrist_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.wrist_pitch.Measured.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.wrist_pitch.Measured.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.wrist_pitch.Measured.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.wrist_pitch.Measured" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.wrist_pitch.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.wrist_pitch.Measured.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.wrist_pitch.Measured" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.wrist_pitch.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.wrist_pitch.Status" BrowseName="1:Status" ParentNodeId="ns=1;s=EmmaArm.Joints.wrist_pitch" DataType="UInt16">
    <DisplayName>Status</DisplayName>
    <Description>wrist_pitch: the drive's status word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.wrist_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.wrist_pitch.FaultCode" BrowseName="1:FaultCode" ParentNodeId="ns=1;s=EmmaArm.Joints.wrist_pitch" DataType="UInt16">
    <DisplayName>FaultCode</DisplayName>
    <Description>wrist_pitch: the drive's fault word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.wrist_pitch</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAObject NodeId="ns=1;s=EmmaArm.Joints.jaw_left" BrowseName="1:jaw_left" ParentNodeId="ns=1;s=EmmaArm.Joints">
    <DisplayName>jaw_left</DisplayName>
    <Description>jaw_left</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.jaw_left.Setpoint</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.jaw_left.Measured</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.jaw_left.Status</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.jaw_left.FaultCode</Reference>
    </References>
  </UAObject>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.jaw_left.Setpoint" BrowseName="1:Setpoint" ParentNodeId="ns=1;s=EmmaArm.Joints.jaw_left" DataType="Double">
    <DisplayName>Setpoint</DisplayName>
    <Description>jaw_left: the commanded angle (a copy of Setpoints.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.jaw_left</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.jaw_left.Setpoint.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.jaw_left.Setpoint.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.jaw_left.Setpoint.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.jaw_left.Setpoint" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.jaw_left.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.jaw_left.Setpoint.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.jaw_left.Setpoint" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.jaw_left.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.jaw_left.Measured" BrowseName="1:Measured" ParentNodeId="ns=1;s=EmmaArm.Joints.jaw_left" DataType="Double">
    <DisplayName>Measured</DisplayName>
    <Description>jaw_left: the measured angle (a copy of Feedback.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.jaw_left</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.jaw_left.Measured.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.jaw_left.Measured.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.jaw_left.Measured.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.jaw_left.Measured" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.jaw_left.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.jaw_left.Measured.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.jaw_left.Measured" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.jaw_left.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.jaw_left.Status" BrowseName="1:Status" ParentNodeId="ns=1;s=EmmaArm.Joints.jaw_left" DataType="UInt16">
    <DisplayName>Status</DisplayName>
    <Description>jaw_left: the drive's status word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.jaw_left</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.jaw_left.FaultCode" BrowseName="1:FaultCode" ParentNodeId="ns=1;s=EmmaArm.Joints.jaw_left" DataType="UInt16">
    <DisplayName>FaultCode</DisplayName>
    <Description>jaw_left: the drive's fault word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.jaw_left</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAObject NodeId="ns=1;s=EmmaArm.Joints.jaw_right" BrowseName="1:jaw_right" ParentNodeId="ns=1;s=EmmaArm.Joints">
    <DisplayName>jaw_right</DisplayName>
    <Description>jaw_right</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=58</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.jaw_right.Setpoint</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.jaw_right.Measured</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.jaw_right.Status</Reference>
      <Reference ReferenceType="HasComponent">ns=1;s=EmmaArm.Joints.jaw_right.FaultCode</Reference>
    </References>
  </UAObject>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.jaw_right.Setpoint" BrowseName="1:Setpoint" ParentNodeId="ns=1;s=EmmaArm.Joints.jaw_right" DataType="Double">
    <DisplayName>Setpoint</DisplayName>
    <Description>jaw_right: the commanded angle (a copy of Setpoints.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.jaw_right</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.jaw_right.Setpoint.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.jaw_right.Setpoint.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.jaw_right.Setpoint.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.jaw_right.Setpoint" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.jaw_right.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.jaw_right.Setpoint.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.jaw_right.Setpoint" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.jaw_right.Setpoint</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.jaw_right.Measured" BrowseName="1:Measured" ParentNodeId="ns=1;s=EmmaArm.Joints.jaw_right" DataType="Double">
    <DisplayName>Measured</DisplayName>
    <Description>jaw_right: the measured angle (a copy of Feedback.Angles).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.jaw_right</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=2368</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.jaw_right.Measured.EURange</Reference>
      <Reference ReferenceType="HasProperty">ns=1;s=EmmaArm.Joints.jaw_right.Measured.EngineeringUnits</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.jaw_right.Measured.EURange" BrowseName="0:EURange" ParentNodeId="ns=1;s=EmmaArm.Joints.jaw_right.Measured" DataType="Range">
    <DisplayName>EURange</DisplayName>
    <Description>EURange</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.jaw_right.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.jaw_right.Measured.EngineeringUnits" BrowseName="0:EngineeringUnits" ParentNodeId="ns=1;s=EmmaArm.Joints.jaw_right.Measured" DataType="EUInformation">
    <DisplayName>EngineeringUnits</DisplayName>
    <Description>EngineeringUnits</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Joints.jaw_right.Measured</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.jaw_right.Status" BrowseName="1:Status" ParentNodeId="ns=1;s=EmmaArm.Joints.jaw_right" DataType="UInt16">
    <DisplayName>Status</DisplayName>
    <Description>jaw_right: the drive's status word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.jaw_right</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;s=EmmaArm.Joints.jaw_right.FaultCode" BrowseName="1:FaultCode" ParentNodeId="ns=1;s=EmmaArm.Joints.jaw_right" DataType="UInt16">
    <DisplayName>FaultCode</DisplayName>
    <Description>jaw_right: the drive's fault word.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Joints.jaw_right</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=63</Reference>
    </References>
  </UAVariable>
  <UAMethod NodeId="ns=1;s=EmmaArm.Simulation.InjectDriveFault" BrowseName="1:InjectDriveFault" ParentNodeId="ns=1;s=EmmaArm.Simulation">
    <DisplayName>InjectDriveFault</DisplayName>
    <Description>One drive reports a fault (Code, default 1) until Release.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Simulation</Reference>
      <Reference ReferenceType="HasProperty">ns=1;i=1</Reference>
      <Reference ReferenceType="HasProperty">ns=1;i=2</Reference>
    </References>
  </UAMethod>
  <UAVariable NodeId="ns=1;i=1" BrowseName="0:InputArguments" ParentNodeId="ns=1;s=EmmaArm.Simulation.InjectDriveFault" ValueRank="0" DataType="Argument">
    <DisplayName>InputArguments</DisplayName>
    <Description>InputArguments</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Simulation.InjectDriveFault</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
      <Reference ReferenceType="HasModellingRule">i=78</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;i=2" BrowseName="0:OutputArguments" ParentNodeId="ns=1;s=EmmaArm.Simulation.InjectDriveFault" ValueRank="0" DataType="Argument">
    <DisplayName>OutputArguments</DisplayName>
    <Description>OutputArguments</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Simulation.InjectDriveFault</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
      <Reference ReferenceType="HasModellingRule">i=78</Reference>
    </References>
  </UAVariable>
  <UAMethod NodeId="ns=1;s=EmmaArm.Simulation.FreezeEncoder" BrowseName="1:FreezeEncoder" ParentNodeId="ns=1;s=EmmaArm.Simulation">
    <DisplayName>FreezeEncoder</DisplayName>
    <Description>One joint's encoder stops counting (the drive does not know).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Simulation</Reference>
      <Reference ReferenceType="HasProperty">ns=1;i=3</Reference>
      <Reference ReferenceType="HasProperty">ns=1;i=4</Reference>
    </References>
  </UAMethod>
  <UAVariable NodeId="ns=1;i=3" BrowseName="0:InputArguments" ParentNodeId="ns=1;s=EmmaArm.Simulation.FreezeEncoder" ValueRank="0" DataType="Argument">
    <DisplayName>InputArguments</DisplayName>
    <Description>InputArguments</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Simulation.FreezeEncoder</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
      <Reference ReferenceType="HasModellingRule">i=78</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;i=4" BrowseName="0:OutputArguments" ParentNodeId="ns=1;s=EmmaArm.Simulation.FreezeEncoder" ValueRank="0" DataType="Argument">
    <DisplayName>OutputArguments</DisplayName>
    <Description>OutputArguments</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Simulation.FreezeEncoder</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
      <Reference ReferenceType="HasModellingRule">i=78</Reference>
    </References>
  </UAVariable>
  <UAMethod NodeId="ns=1;s=EmmaArm.Simulation.Jam" BrowseName="1:Jam" ParentNodeId="ns=1;s=EmmaArm.Simulation">
    <DisplayName>Jam</DisplayName>
    <Description>One joint cannot move; it faults over-torque once driven for 0.25 s.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Simulation</Reference>
      <Reference ReferenceType="HasProperty">ns=1;i=5</Reference>
      <Reference ReferenceType="HasProperty">ns=1;i=6</Reference>
    </References>
  </UAMethod>
  <UAVariable NodeId="ns=1;i=5" BrowseName="0:InputArguments" ParentNodeId="ns=1;s=EmmaArm.Simulation.Jam" ValueRank="0" DataType="Argument">
    <DisplayName>InputArguments</DisplayName>
    <Description>InputArguments</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Simulation.Jam</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
      <Reference ReferenceType="HasModellingRule">i=78</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;i=6" BrowseName="0:OutputArguments" ParentNodeId="ns=1;s=EmmaArm.Simulation.Jam" ValueRank="0" DataType="Argument">
    <DisplayName>OutputArguments</DisplayName>
    <Description>OutputArguments</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Simulation.Jam</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
      <Reference ReferenceType="HasModellingRule">i=78</Reference>
    </References>
  </UAVariable>
  <UAMethod NodeId="ns=1;s=EmmaArm.Simulation.Release" BrowseName="1:Release" ParentNodeId="ns=1;s=EmmaArm.Simulation">
    <DisplayName>Release</DisplayName>
    <Description>Every injected fault taken back (a drive fault clears on the next enable).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Simulation</Reference>
      <Reference ReferenceType="HasProperty">ns=1;i=7</Reference>
    </References>
  </UAMethod>
  <UAVariable NodeId="ns=1;i=7" BrowseName="0:OutputArguments" ParentNodeId="ns=1;s=EmmaArm.Simulation.Release" ValueRank="0" DataType="Argument">
    <DisplayName>OutputArguments</DisplayName>
    <Description>OutputArguments</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Simulation.Release</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
      <Reference ReferenceType="HasModellingRule">i=78</Reference>
    </References>
  </UAVariable>
  <UAMethod NodeId="ns=1;s=EmmaArm.Simulation.StallLink" BrowseName="1:StallLink" ParentNodeId="ns=1;s=EmmaArm.Simulation">
    <DisplayName>StallLink</DisplayName>
    <Description>Stop answering the station for Milliseconds (the drives keep control).</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Simulation</Reference>
      <Reference ReferenceType="HasProperty">ns=1;i=8</Reference>
      <Reference ReferenceType="HasProperty">ns=1;i=9</Reference>
    </References>
  </UAMethod>
  <UAVariable NodeId="ns=1;i=8" BrowseName="0:InputArguments" ParentNodeId="ns=1;s=EmmaArm.Simulation.StallLink" ValueRank="0" DataType="Argument">
    <DisplayName>InputArguments</DisplayName>
    <Description>InputArguments</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Simulation.StallLink</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
      <Reference ReferenceType="HasModellingRule">i=78</Reference>
    </References>
  </UAVariable>
  <UAVariable NodeId="ns=1;i=9" BrowseName="0:OutputArguments" ParentNodeId="ns=1;s=EmmaArm.Simulation.StallLink" ValueRank="0" DataType="Argument">
    <DisplayName>OutputArguments</DisplayName>
    <Description>OutputArguments</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Simulation.StallLink</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
      <Reference ReferenceType="HasModellingRule">i=78</Reference>
    </References>
  </UAVariable>
  <UAMethod NodeId="ns=1;s=EmmaArm.Simulation.Restart" BrowseName="1:Restart" ParentNodeId="ns=1;s=EmmaArm.Simulation">
    <DisplayName>Restart</DisplayName>
    <Description>The drive controller restarts: connections dropped, counter and sequence from zero, drives disabled; the arm stays where it is.</Description>
    <References>
      <Reference ReferenceType="HasComponent" IsForward="false">ns=1;s=EmmaArm.Simulation</Reference>
      <Reference ReferenceType="HasProperty">ns=1;i=10</Reference>
    </References>
  </UAMethod>
  <UAVariable NodeId="ns=1;i=10" BrowseName="0:OutputArguments" ParentNodeId="ns=1;s=EmmaArm.Simulation.Restart" ValueRank="0" DataType="Argument">
    <DisplayName>OutputArguments</DisplayName>
    <Description>OutputArguments</Description>
    <References>
      <Reference ReferenceType="HasProperty" IsForward="false">ns=1;s=EmmaArm.Simulation.Restart</Reference>
      <Reference ReferenceType="HasTypeDefinition">i=68</Reference>
      <Reference ReferenceType="HasModellingRule">i=78</Reference>
    </References>
  </UAVariable>
</UANodeSet>
