<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="FBRMS_Plant" guid="{34a8e900-3d8a-62a4-d81d-135ab5687778}" description="Plant of the flexible-base redundant manipulator: a 3-link planar arm on a 3-DoF spring base whose far end is a mount port; Co-Simulation: joint torques, base force and mount held over each step; Model Exchange: states (q, qd), their derivatives from the forward dynamics, every input (the mount's pose too) the master's to set at each time" version="0.1.0" generationTool="fbrms 0.1.0" variableNamingConvention="structured" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="FBRMS_Plant" needsExecutionTool="false" completedIntegratorStepNotNeeded="true" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="true"/>
  <CoSimulation modelIdentifier="FBRMS_Plant" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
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
    <ScalarVariable name="K_b[1]" valueReference="0" description="Base spring stiffness, x axis" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N/m" min="0" start="1748"/>
    </ScalarVariable>
    <ScalarVariable name="K_b[2]" valueReference="1" description="Base spring stiffness, y axis" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N/m" min="0" start="751"/>
    </ScalarVariable>
    <ScalarVariable name="K_b[3]" valueReference="2" description="Base spring stiffness, rotation axis" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m/rad" min="0" start="39321"/>
    </ScalarVariable>
    <ScalarVariable name="D_b[1]" valueReference="3" description="Base viscous damping, x axis" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.s/m" min="0" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="D_b[2]" valueReference="4" description="Base viscous damping, y axis" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.s/m" min="0" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="D_b[3]" valueReference="5" description="Base viscous damping, rotation axis" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m.s/rad" min="0" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="m_base" valueReference="6" description="Mass of the base body" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="0" start="490.35"/>
    </ScalarVariable>
    <ScalarVariable name="I_base" valueReference="7" description="Moment of inertia of the base body about its centre of mass" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" start="87.56"/>
    </ScalarVariable>
    <ScalarVariable name="l_base" valueReference="8" description="Length of the base body, from its spring-mounted root to joint 1" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="1.006"/>
    </ScalarVariable>
    <ScalarVariable name="lc_base" valueReference="9" description="Distance from the base root to the base body's centre of mass" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="0.7"/>
    </ScalarVariable>
    <ScalarVariable name="m_link[1]" valueReference="10" description="Mass of link 1" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="0" start="55.67"/>
    </ScalarVariable>
    <ScalarVariable name="I_link[1]" valueReference="11" description="Moment of inertia of link 1 about its centre of mass" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" start="49.52"/>
    </ScalarVariable>
    <ScalarVariable name="l_link[1]" valueReference="12" description="Length of link 1, joint to joint" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="2.08"/>
    </ScalarVariable>
    <ScalarVariable name="lc_link[1]" valueReference="13" description="Distance from joint 1 to the centre of mass of link 1" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="1.04"/>
    </ScalarVariable>
    <ScalarVariable name="m_link[2]" valueReference="14" description="Mass of link 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="0" start="91.93"/>
    </ScalarVariable>
    <ScalarVariable name="I_link[2]" valueReference="15" description="Moment of inertia of link 2 about its centre of mass" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" start="74.91"/>
    </ScalarVariable>
    <ScalarVariable name="l_link[2]" valueReference="16" description="Length of link 2, joint to joint" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="2.08"/>
    </ScalarVariable>
    <ScalarVariable name="lc_link[2]" valueReference="17" description="Distance from joint 2 to the centre of mass of link 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="0.78"/>
    </ScalarVariable>
    <ScalarVariable name="m_link[3]" valueReference="18" description="Mass of link 3" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="0" start="456.53"/>
    </ScalarVariable>
    <ScalarVariable name="I_link[3]" valueReference="19" description="Moment of inertia of link 3 about its centre of mass" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" start="80.11"/>
    </ScalarVariable>
    <ScalarVariable name="l_link[3]" valueReference="20" description="Length of link 3, joint to joint (the last link: joint to tip)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="0.862"/>
    </ScalarVariable>
    <ScalarVariable name="lc_link[3]" valueReference="21" description="Distance from joint 3 to the centre of mass of link 3" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="0.475"/>
    </ScalarVariable>
    <ScalarVariable name="q_m_start[1]" valueReference="22" description="Initial angle of joint 1 relative to the previous body" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" start="-0.3440043955680824"/>
    </ScalarVariable>
    <ScalarVariable name="q_m_start[2]" valueReference="23" description="Initial angle of joint 2 relative to the previous body" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" start="0.7853981633974483"/>
    </ScalarVariable>
    <ScalarVariable name="q_m_start[3]" valueReference="24" description="Initial angle of joint 3 relative to the previous body" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" start="-1.0485938145981932"/>
    </ScalarVariable>
    <ScalarVariable name="q_b_start[1]" valueReference="25" description="Initial base deflection from the mount, x axis (mount axes)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q_b_start[2]" valueReference="26" description="Initial base deflection from the mount, y axis (mount axes)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q_b_start[3]" valueReference="27" description="Initial base deflection from the mount, rotation axis (mount axes)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="dt" valueReference="28" description="Largest internal RK4 step; a communication step is split into steps of dt, the last one shorter" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0" start="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="tau[1]" valueReference="29" description="Torque of joint 1 commanded by the controller" causality="input" variability="continuous">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="tau[2]" valueReference="30" description="Torque of joint 2 commanded by the controller" causality="input" variability="continuous">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="tau[3]" valueReference="31" description="Torque of joint 3 commanded by the controller" causality="input" variability="continuous">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="F_base_x" valueReference="32" description="External force on the base root, x, world frame" causality="input" variability="continuous">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="F_base_y" valueReference="33" description="External force on the base root, y, world frame" causality="input" variability="continuous">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="M_base_z" valueReference="34" description="External torque on the base about z" causality="input" variability="continuous">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="mount_x" valueReference="35" description="Mount (the base springs' far end, a point of the station), x position, inertial frame" causality="input" variability="continuous">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="mount_vx" valueReference="36" description="Mount velocity, x position rate, inertial frame (an input's is held over a step, the pose moving on with it)" causality="input" variability="continuous">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="mount_y" valueReference="37" description="Mount (the base springs' far end, a point of the station), y position, inertial frame" causality="input" variability="continuous">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="mount_vy" valueReference="38" description="Mount velocity, y position rate, inertial frame (an input's is held over a step, the pose moving on with it)" causality="input" variability="continuous">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="mount_theta" valueReference="39" description="Mount (the base springs' far end, a point of the station), rotation, inertial frame" causality="input" variability="continuous">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="mount_omega" valueReference="40" description="Mount velocity, rotation rate, inertial frame (an input's is held over a step, the pose moving on with it)" causality="input" variability="continuous">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q_b[1]" valueReference="41" description="Base root pose, x axis, inertial frame (the deflection on the fixed mount)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="q_b[2]" valueReference="42" description="Base root pose, y axis, inertial frame (the deflection on the fixed mount)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="q_b[3]" valueReference="43" description="Base root pose, rotation axis, inertial frame (the deflection on the fixed mount)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="q_m[1]" valueReference="44" description="Angle of joint 1" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="q_m[2]" valueReference="45" description="Angle of joint 2" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="q_m[3]" valueReference="46" description="Angle of joint 3" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="qd_b[1]" valueReference="47" description="Base root velocity, x axis, inertial frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="qd_b[2]" valueReference="48" description="Base root velocity, y axis, inertial frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="qd_b[3]" valueReference="49" description="Base root velocity, rotation axis, inertial frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="qd_m[1]" valueReference="50" description="Rate of joint 1" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="qd_m[2]" valueReference="51" description="Rate of joint 2" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="qd_m[3]" valueReference="52" description="Rate of joint 3" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="x_E" valueReference="53" description="End-effector (tip) x position, inertial frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="y_E" valueReference="54" description="End-effector (tip) y position, inertial frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="F_ext[1]" valueReference="55" description="Reaction of the arm on the base, F_ext = H_bm qdd_m + C_b (eq 7), x axis" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="F_ext[2]" valueReference="56" description="Reaction of the arm on the base, F_ext = H_bm qdd_m + C_b (eq 7), y axis" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="F_ext[3]" valueReference="57" description="Reaction of the arm on the base, F_ext = H_bm qdd_m + C_b (eq 7), rotation axis" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="base_energy" valueReference="58" description="Base energy E_b = 1/2 qd_b^T H_b qd_b + 1/2 q_b^T K_b q_b (eq 25), of the deflection and rate relative to the mount" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="mount_force_x" valueReference="59" description="What the base springs and dampers put on the mount, x axis, inertial frame (the moment includes the twist of off-axis translational springs)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="mount_force_y" valueReference="60" description="What the base springs and dampers put on the mount, y axis, inertial frame (the moment includes the twist of off-axis translational springs)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="mount_moment_z" valueReference="61" description="What the base springs and dampers put on the mount, rotation axis, inertial frame (the moment includes the twist of off-axis translational springs)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="mechanical_energy" valueReference="62" description="Mechanical energy of arm and base: kinetic in the inertial frame plus the base springs' (the torques, the base force and a moving mount put power in)" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="max_base_translation" valueReference="63" description="Divergence bound on the base's translation from the mount: beyond it the run stops as diverged" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="max_base_rotation" valueReference="64" description="Divergence bound on the base's rotation from the mount: beyond it the run stops as diverged" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" min="0" start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="der(q_b[1])" valueReference="65" description="Derivative of q_b[1]: the base root's velocity, x axis" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s" derivative="42"/>
    </ScalarVariable>
    <ScalarVariable name="der(q_b[2])" valueReference="66" description="Derivative of q_b[2]: the base root's velocity, y axis" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s" derivative="43"/>
    </ScalarVariable>
    <ScalarVariable name="der(q_b[3])" valueReference="67" description="Derivative of q_b[3]: the base root's velocity, rotation axis" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s" derivative="44"/>
    </ScalarVariable>
    <ScalarVariable name="der(q_m[1])" valueReference="68" description="Derivative of q_m[1]: the rate of joint 1" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s" derivative="45"/>
    </ScalarVariable>
    <ScalarVariable name="der(q_m[2])" valueReference="69" description="Derivative of q_m[2]: the rate of joint 2" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s" derivative="46"/>
    </ScalarVariable>
    <ScalarVariable name="der(q_m[3])" valueReference="70" description="Derivative of q_m[3]: the rate of joint 3" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s" derivative="47"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd_b[1])" valueReference="71" description="Derivative of qd_b[1]: the base root's acceleration, x axis (forward dynamics)" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s2" derivative="48"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd_b[2])" valueReference="72" description="Derivative of qd_b[2]: the base root's acceleration, y axis (forward dynamics)" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s2" derivative="49"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd_b[3])" valueReference="73" description="Derivative of qd_b[3]: the base root's acceleration, rotation axis (forward dynamics)" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s2" derivative="50"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd_m[1])" valueReference="74" description="Derivative of qd_m[1]: the acceleration of joint 1 (forward dynamics)" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s2" derivative="51"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd_m[2])" valueReference="75" description="Derivative of qd_m[2]: the acceleration of joint 2 (forward dynamics)" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s2" derivative="52"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd_m[3])" valueReference="76" description="Derivative of qd_m[3]: the acceleration of joint 3 (forward dynamics)" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s2" derivative="53"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="42" dependencies="42"/>
      <Unknown index="43" dependencies="43"/>
      <Unknown index="44" dependencies="44"/>
      <Unknown index="45" dependencies="45"/>
      <Unknown index="46" dependencies="46"/>
      <Unknown index="47" dependencies="47"/>
      <Unknown index="48" dependencies="48"/>
      <Unknown index="49" dependencies="49"/>
      <Unknown index="50" dependencies="50"/>
      <Unknown index="51" dependencies="51"/>
      <Unknown index="52" dependencies="52"/>
      <Unknown index="53" dependencies="53"/>
      <Unknown index="54" dependencies="42 43 44 45 46 47"/>
      <Unknown index="55" dependencies="42 43 44 45 46 47"/>
      <Unknown index="56" dependencies="30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53"/>
      <Unknown index="57" dependencies="30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53"/>
      <Unknown index="58" dependencies="30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53"/>
      <Unknown index="59" dependencies="36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53"/>
      <Unknown index="60" dependencies="36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53"/>
      <Unknown index="61" dependencies="36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53"/>
      <Unknown index="62" dependencies="36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53"/>
      <Unknown index="63" dependencies="36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53"/>
    </Outputs>
    <Derivatives>
      <Unknown index="66" dependencies="48"/>
      <Unknown index="67" dependencies="49"/>
      <Unknown index="68" dependencies="50"/>
      <Unknown index="69" dependencies="51"/>
      <Unknown index="70" dependencies="52"/>
      <Unknown index="71" dependencies="53"/>
      <Unknown index="72" dependencies="30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53"/>
      <Unknown index="73" dependencies="30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53"/>
      <Unknown index="74" dependencies="30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53"/>
      <Unknown index="75" dependencies="30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53"/>
      <Unknown index="76" dependencies="30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53"/>
      <Unknown index="77" dependencies="30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="42"/>
      <Unknown index="43"/>
      <Unknown index="44"/>
      <Unknown index="45" dependencies="23"/>
      <Unknown index="46" dependencies="24"/>
      <Unknown index="47" dependencies="25"/>
      <Unknown index="48" dependencies=""/>
      <Unknown index="49" dependencies=""/>
      <Unknown index="50" dependencies=""/>
      <Unknown index="51" dependencies=""/>
      <Unknown index="52" dependencies=""/>
      <Unknown index="53" dependencies=""/>
      <Unknown index="54"/>
      <Unknown index="55"/>
      <Unknown index="56"/>
      <Unknown index="57"/>
      <Unknown index="58"/>
      <Unknown index="59"/>
      <Unknown index="60"/>
      <Unknown index="61"/>
      <Unknown index="62"/>
      <Unknown index="63"/>
      <Unknown index="66" dependencies=""/>
      <Unknown index="67" dependencies=""/>
      <Unknown index="68" dependencies=""/>
      <Unknown index="69" dependencies=""/>
      <Unknown index="70" dependencies=""/>
      <Unknown index="71" dependencies=""/>
      <Unknown index="72" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 30 31 32 33 34 35 36 37 38 39 40 41"/>
      <Unknown index="73" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 30 31 32 33 34 35 36 37 38 39 40 41"/>
      <Unknown index="74" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 30 31 32 33 34 35 36 37 38 39 40 41"/>
      <Unknown index="75" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 30 31 32 33 34 35 36 37 38 39 40 41"/>
      <Unknown index="76" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 30 31 32 33 34 35 36 37 38 39 40 41"/>
      <Unknown index="77" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 30 31 32 33 34 35 36 37 38 39 40 41"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
