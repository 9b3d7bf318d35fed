<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="FBRMS_Station" guid="{abe3ca46-7796-da81-9578-f565f2d01b4e}" description="Station module for the flexible-base redundant manipulator: a rigid body on springs to the inertial frame (x, y, rotation) carrying the arm's mount; Co-Simulation: the mount force held over each step; Model Exchange: states (q_station, qd_station), their derivatives from its dynamics, the mount force the master's to set at each time" version="0.1.0" generationTool="fbrms 0.1.0" variableNamingConvention="structured" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="FBRMS_Station" needsExecutionTool="false" completedIntegratorStepNotNeeded="true" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="true"/>
  <CoSimulation modelIdentifier="FBRMS_Station" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="1">
      <BaseUnit/>
    </Unit>
    <Unit name="kg">
      <BaseUnit kg="1"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
    </Unit>
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
    </Unit>
    <Unit name="1/s">
      <BaseUnit s="-1"/>
    </Unit>
    <Unit name="1/s2">
      <BaseUnit s="-2"/>
    </Unit>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="N/m">
      <BaseUnit kg="1" s="-2"/>
    </Unit>
    <Unit name="N.m/rad">
      <BaseUnit kg="1" m="2" s="-2" rad="-1"/>
    </Unit>
    <Unit name="N.s/m">
      <BaseUnit kg="1" s="-1"/>
    </Unit>
    <Unit name="N.m.s/rad">
      <BaseUnit kg="1" m="2" s="-1" rad="-1"/>
    </Unit>
    <Unit name="1/(N2.s)">
      <BaseUnit kg="-2" m="-2" s="3"/>
    </Unit>
    <Unit name="J.s">
      <BaseUnit kg="1" m="2" s="-1"/>
    </Unit>
    <Unit name="J/rad2">
      <BaseUnit kg="1" m="2" s="-2" rad="-2"/>
    </Unit>
    <Unit name="J.s2/rad2">
      <BaseUnit kg="1" m="2" rad="-2"/>
    </Unit>
    <Unit name="J.s4/rad2">
      <BaseUnit kg="1" m="2" s="2" rad="-2"/>
    </Unit>
    <Unit name="J">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="rad/s2">
      <BaseUnit s="-2" rad="1"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="Refused calls and failures: wrong state, bad pointers or value references, invalid values"/>
    <Category name="logStatusWarning" description="Questionable but accepted use"/>
    <Category name="logStatusDiscard" description="Steps the simulation could not complete (divergence, singular configuration)"/>
    <Category name="logCalls" description="Every API call with its arguments (verbose)"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="100" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="M_station[1]" valueReference="0" description="Station module's inertia on the x axis: its mass" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="0" start="4000"/>
    </ScalarVariable>
    <ScalarVariable name="M_station[2]" valueReference="1" description="Station module's inertia on the y axis: its mass" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="0" start="4000"/>
    </ScalarVariable>
    <ScalarVariable name="M_station[3]" valueReference="2" description="Station module's inertia on the rotation axis: its moment of inertia about z" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" start="30000"/>
    </ScalarVariable>
    <ScalarVariable name="K_station[1]" valueReference="3" description="Stiffness of the station module's springs to the inertial frame, x axis" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N/m" min="0" start="80000"/>
    </ScalarVariable>
    <ScalarVariable name="K_station[2]" valueReference="4" description="Stiffness of the station module's springs to the inertial frame, y axis" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N/m" min="0" start="60000"/>
    </ScalarVariable>
    <ScalarVariable name="K_station[3]" valueReference="5" description="Stiffness of the station module's springs to the inertial frame, rotation axis" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m/rad" min="0" start="500000"/>
    </ScalarVariable>
    <ScalarVariable name="D_station[1]" valueReference="6" description="Viscous damping of the station module to the inertial frame, x axis" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.s/m" min="0" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="D_station[2]" valueReference="7" description="Viscous damping of the station module to the inertial frame, y axis" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.s/m" min="0" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="D_station[3]" valueReference="8" description="Viscous damping of the station module to the inertial frame, rotation axis" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m.s/rad" min="0" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q_station_start[1]" valueReference="9" description="Initial pose of the station module (the mount), x axis, inertial frame; it starts at rest" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q_station_start[2]" valueReference="10" description="Initial pose of the station module (the mount), y axis, inertial frame; it starts at rest" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q_station_start[3]" valueReference="11" description="Initial pose of the station module (the mount), rotation axis, inertial frame; it starts at rest" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="dt" valueReference="12" description="Largest internal RK4 step; a communication step is split into steps of dt, the last one shorter" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0" start="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="mount_force_x" valueReference="13" description="What the base springs and dampers put on the mount, x axis, inertial frame (the moment includes the twist of off-axis translational springs)" causality="input" variability="continuous">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="mount_force_y" valueReference="14" description="What the base springs and dampers put on the mount, y axis, inertial frame (the moment includes the twist of off-axis translational springs)" causality="input" variability="continuous">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="mount_moment_z" valueReference="15" description="What the base springs and dampers put on the mount, rotation axis, inertial frame (the moment includes the twist of off-axis translational springs)" causality="input" variability="continuous">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="mount_x" valueReference="16" description="Mount (the base springs' far end, a point of the station), x position, inertial frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="mount_vx" valueReference="17" description="Mount velocity, x position rate, inertial frame (an input's is held over a step, the pose moving on with it)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="mount_y" valueReference="18" description="Mount (the base springs' far end, a point of the station), y position, inertial frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="mount_vy" valueReference="19" description="Mount velocity, y position rate, inertial frame (an input's is held over a step, the pose moving on with it)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="mount_theta" valueReference="20" description="Mount (the base springs' far end, a point of the station), rotation, inertial frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="mount_omega" valueReference="21" description="Mount velocity, rotation rate, inertial frame (an input's is held over a step, the pose moving on with it)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="station_energy" valueReference="22" description="Station module's energy: kinetic plus its springs' (with the plant's mechanical_energy, the coupled system's energy)" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="q_station[1]" valueReference="23" description="Station module's pose, x axis, inertial frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="q_station[2]" valueReference="24" description="Station module's pose, y axis, inertial frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="q_station[3]" valueReference="25" description="Station module's pose, rotation axis, inertial frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="qd_station[1]" valueReference="26" description="Station module's rate of q_station[1], x axis" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="qd_station[2]" valueReference="27" description="Station module's rate of q_station[2], y axis" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="qd_station[3]" valueReference="28" description="Station module's rate of q_station[3], rotation axis" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="der(q_station[1])" valueReference="29" description="Derivative of q_station[1]: the station module's rate, x axis" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s" derivative="24"/>
    </ScalarVariable>
    <ScalarVariable name="der(q_station[2])" valueReference="30" description="Derivative of q_station[2]: the station module's rate, y axis" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s" derivative="25"/>
    </ScalarVariable>
    <ScalarVariable name="der(q_station[3])" valueReference="31" description="Derivative of q_station[3]: the station module's rate, rotation axis" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s" derivative="26"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd_station[1])" valueReference="32" description="Derivative of qd_station[1]: the station module's acceleration, x axis" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s2" derivative="27"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd_station[2])" valueReference="33" description="Derivative of qd_station[2]: the station module's acceleration, y axis" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s2" derivative="28"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd_station[3])" valueReference="34" description="Derivative of qd_station[3]: the station module's acceleration, rotation axis" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s2" derivative="29"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="17" dependencies="24"/>
      <Unknown index="18" dependencies="27"/>
      <Unknown index="19" dependencies="25"/>
      <Unknown index="20" dependencies="28"/>
      <Unknown index="21" dependencies="26"/>
      <Unknown index="22" dependencies="29"/>
      <Unknown index="23" dependencies="24 25 26 27 28 29"/>
      <Unknown index="24" dependencies="24"/>
      <Unknown index="25" dependencies="25"/>
      <Unknown index="26" dependencies="26"/>
      <Unknown index="27" dependencies="27"/>
      <Unknown index="28" dependencies="28"/>
      <Unknown index="29" dependencies="29"/>
    </Outputs>
    <Derivatives>
      <Unknown index="30" dependencies="27"/>
      <Unknown index="31" dependencies="28"/>
      <Unknown index="32" dependencies="29"/>
      <Unknown index="33" dependencies="14 24 27"/>
      <Unknown index="34" dependencies="15 25 28"/>
      <Unknown index="35" dependencies="16 26 29"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="17" dependencies="10"/>
      <Unknown index="18" dependencies=""/>
      <Unknown index="19" dependencies="11"/>
      <Unknown index="20" dependencies=""/>
      <Unknown index="21" dependencies="12"/>
      <Unknown index="22" dependencies=""/>
      <Unknown index="23"/>
      <Unknown index="24" dependencies="10"/>
      <Unknown index="25" dependencies="11"/>
      <Unknown index="26" dependencies="12"/>
      <Unknown index="27" dependencies=""/>
      <Unknown index="28" dependencies=""/>
      <Unknown index="29" dependencies=""/>
      <Unknown index="30" dependencies=""/>
      <Unknown index="31" dependencies=""/>
      <Unknown index="32" dependencies=""/>
      <Unknown index="33" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 14 15 16"/>
      <Unknown index="34" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 14 15 16"/>
      <Unknown index="35" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 14 15 16"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
