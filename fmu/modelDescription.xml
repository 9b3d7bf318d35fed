<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="FBRMS" guid="{45331114-a514-6e3a-143c-0354bb7bec74}" description="Flexible-base redundant manipulator (3-link planar arm on a 3-DoF spring base) under null-space reaction control (NONE, MBDF, BEDP, LQR, COUPLED); Model Exchange: states (q, qd), the sampled-data controller as time events at t_start + k dt, its torque held in between" version="0.1.0" generationTool="fbrms 0.1.0" variableNamingConvention="structured" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="FBRMS" needsExecutionTool="false" completedIntegratorStepNotNeeded="true" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <CoSimulation modelIdentifier="FBRMS" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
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
  <TypeDefinitions>
    <SimpleType name="Law" description="Null-space reaction-control law">
      <Enumeration>
        <Item name="none" value="0" description="no null-space control: only the joint damping D_mc acts on the self-motion"/>
        <Item name="mbdf" value="1" description="minimum base deflection force: drive the base reaction to zero (paper eq 21)"/>
        <Item name="bedp" value="2" description="base energy dissipation path: drive the base reaction to G qd_b (eq 29)"/>
        <Item name="lqr" value="3" description="LQR on the base state: drive the base reaction to -W^-1 B^T P x_b (eqs 30-38)"/>
        <Item name="coupled" value="4" description="LQR on the whole closed loop, self-motion included: the null-space acceleration that minimises base energy with a posture anchor"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="ReferenceSource" description="Where the end-effector reference comes from">
      <Enumeration>
        <Item name="figure_eight" value="0" description="the internal figure-eight (A_x, A_y, T_traj) centred on the initial tip position"/>
        <Item name="external" value="1" description="the inputs x_d, y_d, vx_d, vy_d, ax_d, ay_d"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="Refused calls and failures: wrong state, bad pointers or value references, invalid values"/>
    <Category name="logStatusWarning" description="Questionable but accepted use"/>
    <Category name="logStatusDiscard" description="Steps the simulation could not complete (divergence, singular configuration)"/>
    <Category name="logCalls" description="Every API call with its arguments (verbose)"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="100" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="controller" valueReference="0" description="Null-space reaction-control law: none (0), mbdf (1), bedp (2), lqr (3), coupled (4)" causality="parameter" variability="fixed" initial="exact">
      <Enumeration declaredType="Law" start="3"/>
    </ScalarVariable>
    <ScalarVariable name="reference_source" valueReference="1" description="End-effector reference: internal figure_eight (0) or the external inputs x_d..ay_d (1)" causality="parameter" variability="fixed" initial="exact">
      <Enumeration declaredType="ReferenceSource" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="Kp" valueReference="2" description="Task position gain, K_p = Kp I (eq 41)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1/s2" min="0" start="200"/>
    </ScalarVariable>
    <ScalarVariable name="Kd" valueReference="3" description="Task velocity gain, K_d = Kd I (eq 41)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1/s" min="0" start="14.14"/>
    </ScalarVariable>
    <ScalarVariable name="D_mc[1]" valueReference="4" description="Joint damping of the self-motion, joint 1 (D_mc, eq 42)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m.s/rad" min="0" start="195"/>
    </ScalarVariable>
    <ScalarVariable name="D_mc[2]" valueReference="5" description="Joint damping of the self-motion, joint 2 (D_mc, eq 42)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m.s/rad" min="0" start="130"/>
    </ScalarVariable>
    <ScalarVariable name="D_mc[3]" valueReference="6" description="Joint damping of the self-motion, joint 3 (D_mc, eq 42)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m.s/rad" min="0" start="104"/>
    </ScalarVariable>
    <ScalarVariable name="G[1]" valueReference="7" description="BEDP base damping gain, x axis (G, eq 29)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.s/m" min="0" start="1500"/>
    </ScalarVariable>
    <ScalarVariable name="G[2]" valueReference="8" description="BEDP base damping gain, y axis (G, eq 29)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.s/m" min="0" start="1000"/>
    </ScalarVariable>
    <ScalarVariable name="G[3]" valueReference="9" description="BEDP base damping gain, rotation axis (G, eq 29)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m.s/rad" min="0" start="500"/>
    </ScalarVariable>
    <ScalarVariable name="W" valueReference="10" description="LQR weight of the base reaction, W = W I (eq 33); its third axis weighs N m^2 alike" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1/(N2.s)" min="0" start="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="q_phi" valueReference="11" description="COUPLED weight on the self-motion's displacement from the start posture (its cost is in J, twice the base energy plus this anchor)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="J/rad2" min="0" start="50"/>
    </ScalarVariable>
    <ScalarVariable name="q_phidot" valueReference="12" description="COUPLED weight on the self-motion's rate" causality="parameter" variability="fixed" initial="exact">
      <Real unit="J.s2/rad2" min="0" start="10"/>
    </ScalarVariable>
    <ScalarVariable name="r_u" valueReference="13" description="COUPLED weight on its input, the null-space acceleration (positive)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="J.s4/rad2" min="0" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="coupled_refresh_period" valueReference="14" description="Time between COUPLED's re-linearisations of the closed loop and Riccati updates (0: at every evaluation)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0" start="0.02"/>
    </ScalarVariable>
    <ScalarVariable name="coupled_feedforward" valueReference="15" description="Scale of COUPLED's feedforward of the reference's drift: 1 the quasi-static optimum, 0 the regulator alone" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="1" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="relative_rank_cutoff" valueReference="16" description="Arms of 4 or more links: directions of H_bm S weaker than this fraction of the strongest are dropped (0 keeps them all: the exact laws; below 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="1" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="K_b[1]" valueReference="17" description="Base spring stiffness, x axis" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N/m" min="0" start="1748"/>
    </ScalarVariable>
    <ScalarVariable name="K_b[2]" valueReference="18" description="Base spring stiffness, y axis" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N/m" min="0" start="751"/>
    </ScalarVariable>
    <ScalarVariable name="K_b[3]" valueReference="19" description="Base spring stiffness, rotation axis" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m/rad" min="0" start="39321"/>
    </ScalarVariable>
    <ScalarVariable name="D_b[1]" valueReference="20" description="Base viscous damping, x axis" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.s/m" min="0" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="D_b[2]" valueReference="21" description="Base viscous damping, y axis" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.s/m" min="0" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="D_b[3]" valueReference="22" description="Base viscous damping, rotation axis" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m.s/rad" min="0" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="m_base" valueReference="23" description="Mass of the base body" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="0" start="490.35"/>
    </ScalarVariable>
    <ScalarVariable name="I_base" valueReference="24" description="Moment of inertia of the base body about its centre of mass" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" start="87.56"/>
    </ScalarVariable>
    <ScalarVariable name="l_base" valueReference="25" description="Length of the base body, from its spring-mounted root to joint 1" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="1.006"/>
    </ScalarVariable>
    <ScalarVariable name="lc_base" valueReference="26" description="Distance from the base root to the base body's centre of mass" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="0.7"/>
    </ScalarVariable>
    <ScalarVariable name="m_link[1]" valueReference="27" description="Mass of link 1" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="0" start="55.67"/>
    </ScalarVariable>
    <ScalarVariable name="I_link[1]" valueReference="28" description="Moment of inertia of link 1 about its centre of mass" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" start="49.52"/>
    </ScalarVariable>
    <ScalarVariable name="l_link[1]" valueReference="29" description="Length of link 1, joint to joint" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="2.08"/>
    </ScalarVariable>
    <ScalarVariable name="lc_link[1]" valueReference="30" description="Distance from joint 1 to the centre of mass of link 1" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="1.04"/>
    </ScalarVariable>
    <ScalarVariable name="m_link[2]" valueReference="31" description="Mass of link 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="0" start="91.93"/>
    </ScalarVariable>
    <ScalarVariable name="I_link[2]" valueReference="32" description="Moment of inertia of link 2 about its centre of mass" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" start="74.91"/>
    </ScalarVariable>
    <ScalarVariable name="l_link[2]" valueReference="33" description="Length of link 2, joint to joint" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="2.08"/>
    </ScalarVariable>
    <ScalarVariable name="lc_link[2]" valueReference="34" description="Distance from joint 2 to the centre of mass of link 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="0.78"/>
    </ScalarVariable>
    <ScalarVariable name="m_link[3]" valueReference="35" description="Mass of link 3" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="0" start="456.53"/>
    </ScalarVariable>
    <ScalarVariable name="I_link[3]" valueReference="36" description="Moment of inertia of link 3 about its centre of mass" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" start="80.11"/>
    </ScalarVariable>
    <ScalarVariable name="l_link[3]" valueReference="37" description="Length of link 3, joint to joint (the last link: joint to tip)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="0.862"/>
    </ScalarVariable>
    <ScalarVariable name="lc_link[3]" valueReference="38" description="Distance from joint 3 to the centre of mass of link 3" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="0.475"/>
    </ScalarVariable>
    <ScalarVariable name="q_m_start[1]" valueReference="39" description="Initial angle of joint 1 relative to the previous body" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" start="-0.3440043955680824"/>
    </ScalarVariable>
    <ScalarVariable name="q_m_start[2]" valueReference="40" description="Initial angle of joint 2 relative to the previous body" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" start="0.7853981633974483"/>
    </ScalarVariable>
    <ScalarVariable name="q_m_start[3]" valueReference="41" description="Initial angle of joint 3 relative to the previous body" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" start="-1.0485938145981932"/>
    </ScalarVariable>
    <ScalarVariable name="q_b_start[1]" valueReference="42" description="Initial base deflection from the mount, x axis (mount axes)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q_b_start[2]" valueReference="43" description="Initial base deflection from the mount, y axis (mount axes)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q_b_start[3]" valueReference="44" description="Initial base deflection from the mount, rotation axis (mount axes)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="A_x" valueReference="45" description="Figure-eight half-width in x (internal reference)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.3"/>
    </ScalarVariable>
    <ScalarVariable name="A_y" valueReference="46" description="Figure-eight half-height in y (internal reference)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.8"/>
    </ScalarVariable>
    <ScalarVariable name="T_traj" valueReference="47" description="Duration of the figure-eight's one cycle; the point is held afterwards" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0" start="40"/>
    </ScalarVariable>
    <ScalarVariable name="dt" valueReference="48" description="Largest internal RK4 step; a communication step is split into steps of dt, the last one shorter" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0" start="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="x_d" valueReference="49" description="External reference: desired tip x position" causality="input" variability="continuous">
      <Real unit="m" start="5.552699615786256"/>
    </ScalarVariable>
    <ScalarVariable name="y_d" valueReference="50" description="External reference: desired tip y position" causality="input" variability="continuous">
      <Real unit="m" start="-0.30475532097693087"/>
    </ScalarVariable>
    <ScalarVariable name="vx_d" valueReference="51" description="External reference: desired tip x velocity" causality="input" variability="continuous">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="vy_d" valueReference="52" description="External reference: desired tip y velocity" causality="input" variability="continuous">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="ax_d" valueReference="53" description="External reference: desired tip x acceleration" causality="input" variability="continuous">
      <Real unit="m/s2" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="ay_d" valueReference="54" description="External reference: desired tip y acceleration" causality="input" variability="continuous">
      <Real unit="m/s2" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="F_base_x" valueReference="55" description="External force on the base root, x, world frame" causality="input" variability="continuous">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="F_base_y" valueReference="56" description="External force on the base root, y, world frame" causality="input" variability="continuous">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="M_base_z" valueReference="57" description="External torque on the base about z" causality="input" variability="continuous">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="mount_x" valueReference="58" description="Mount (the base springs' far end, a point of the station), x position, inertial frame" causality="input" variability="continuous">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="mount_vx" valueReference="59" description="Mount velocity, x position rate, inertial frame (an input's is held over a step, the pose moving on with it)" causality="input" variability="continuous">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="mount_y" valueReference="60" description="Mount (the base springs' far end, a point of the station), y position, inertial frame" causality="input" variability="continuous">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="mount_vy" valueReference="61" description="Mount velocity, y position rate, inertial frame (an input's is held over a step, the pose moving on with it)" causality="input" variability="continuous">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="mount_theta" valueReference="62" description="Mount (the base springs' far end, a point of the station), rotation, inertial frame" causality="input" variability="continuous">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="mount_omega" valueReference="63" description="Mount velocity, rotation rate, inertial frame (an input's is held over a step, the pose moving on with it)" causality="input" variability="continuous">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q_b[1]" valueReference="64" description="Base root pose, x axis, inertial frame (the deflection on the fixed mount)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="q_b[2]" valueReference="65" description="Base root pose, y axis, inertial frame (the deflection on the fixed mount)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="q_b[3]" valueReference="66" description="Base root pose, rotation axis, inertial frame (the deflection on the fixed mount)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="q_m[1]" valueReference="67" description="Angle of joint 1" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="q_m[2]" valueReference="68" description="Angle of joint 2" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="q_m[3]" valueReference="69" description="Angle of joint 3" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="qd_b[1]" valueReference="70" description="Base root velocity, x axis, inertial frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="qd_b[2]" valueReference="71" description="Base root velocity, y axis, inertial frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="qd_b[3]" valueReference="72" description="Base root velocity, rotation axis, inertial frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="qd_m[1]" valueReference="73" description="Rate of joint 1" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="qd_m[2]" valueReference="74" description="Rate of joint 2" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="qd_m[3]" valueReference="75" description="Rate of joint 3" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="x_E" valueReference="76" description="End-effector (tip) x position, inertial frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="y_E" valueReference="77" description="End-effector (tip) y position, inertial frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="x_ref" valueReference="78" description="Reference tip x position in use, mount frame (internal figure-eight or x_d)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="y_ref" valueReference="79" description="Reference tip y position in use, mount frame (internal figure-eight or y_d)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="tracking_error" valueReference="80" description="Tracking error norm |x - x_d| (the reference carried with the mount)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="F_ext[1]" valueReference="81" description="Reaction of the arm on the base, F_ext = H_bm qdd_m + C_b (eq 7), x axis" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="F_ext[2]" valueReference="82" description="Reaction of the arm on the base, F_ext = H_bm qdd_m + C_b (eq 7), y axis" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="F_ext[3]" valueReference="83" description="Reaction of the arm on the base, F_ext = H_bm qdd_m + C_b (eq 7), rotation axis" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="base_energy" valueReference="84" description="Base energy E_b = 1/2 qd_b^T H_b qd_b + 1/2 q_b^T K_b q_b (eq 25), of the deflection and rate relative to the mount" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="base_energy_integral" valueReference="85" description="Time integral of E_b since the start (trapezoidal over the internal steps)" causality="output" variability="continuous" initial="calculated">
      <Real unit="J.s"/>
    </ScalarVariable>
    <ScalarVariable name="tau[1]" valueReference="86" description="Torque of joint 1 commanded by the controller" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="tau[2]" valueReference="87" description="Torque of joint 2 commanded by the controller" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="tau[3]" valueReference="88" description="Torque of joint 3 commanded by the controller" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="redundancy_health" valueReference="89" description="Health of the redundancy resolution: smallest kept singular value of H_bm S over ||H_bm||_F (dimensionless); the reaction laws stop below 5e-3" causality="output" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="mount_force_x" valueReference="90" description="What the base springs and dampers put on the mount, x axis, inertial frame (the moment includes the twist of off-axis translational springs)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="mount_force_y" valueReference="91" description="What the base springs and dampers put on the mount, y axis, inertial frame (the moment includes the twist of off-axis translational springs)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="mount_moment_z" valueReference="92" description="What the base springs and dampers put on the mount, rotation axis, inertial frame (the moment includes the twist of off-axis translational springs)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="rms_tracking_error" valueReference="93" description="RMS of the tracking error |x - x_d| over the internal steps since the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="max_tracking_error" valueReference="94" description="Largest tracking error |x - x_d| since the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="peak_base_translation" valueReference="95" description="Largest base translation |(x_b, y_b)| from the mount since the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="peak_base_rotation" valueReference="96" description="Largest base rotation |theta_b| from the mount since the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="peak_tau[1]" valueReference="97" description="Largest |torque| of joint 1 since the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="peak_tau[2]" valueReference="98" description="Largest |torque| of joint 2 since the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="peak_tau[3]" valueReference="99" description="Largest |torque| of joint 3 since the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="kinematic_floor" valueReference="100" description="Smallest singular value of J_m below which the arm is called kinematically singular and the run stops" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="relative_health_floor" valueReference="101" description="Smallest health of H_bm S relative to ||H_bm|| below which the reaction laws stop (below 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="1" start="0.005"/>
    </ScalarVariable>
    <ScalarVariable name="max_base_translation" valueReference="102" description="Divergence bound on the base's translation from the mount: beyond it the run stops as diverged" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="max_base_rotation" valueReference="103" description="Divergence bound on the base's rotation from the mount: beyond it the run stops as diverged" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" min="0" start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="der(q_b[1])" valueReference="104" description="Derivative of q_b[1]: the base root's velocity, x axis" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s" derivative="65"/>
    </ScalarVariable>
    <ScalarVariable name="der(q_b[2])" valueReference="105" description="Derivative of q_b[2]: the base root's velocity, y axis" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s" derivative="66"/>
    </ScalarVariable>
    <ScalarVariable name="der(q_b[3])" valueReference="106" description="Derivative of q_b[3]: the base root's velocity, rotation axis" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s" derivative="67"/>
    </ScalarVariable>
    <ScalarVariable name="der(q_m[1])" valueReference="107" description="Derivative of q_m[1]: the rate of joint 1" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s" derivative="68"/>
    </ScalarVariable>
    <ScalarVariable name="der(q_m[2])" valueReference="108" description="Derivative of q_m[2]: the rate of joint 2" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s" derivative="69"/>
    </ScalarVariable>
    <ScalarVariable name="der(q_m[3])" valueReference="109" description="Derivative of q_m[3]: the rate of joint 3" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s" derivative="70"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd_b[1])" valueReference="110" description="Derivative of qd_b[1]: the base root's acceleration, x axis (forward dynamics)" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s2" derivative="71"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd_b[2])" valueReference="111" description="Derivative of qd_b[2]: the base root's acceleration, y axis (forward dynamics)" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s2" derivative="72"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd_b[3])" valueReference="112" description="Derivative of qd_b[3]: the base root's acceleration, rotation axis (forward dynamics)" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s2" derivative="73"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd_m[1])" valueReference="113" description="Derivative of qd_m[1]: the acceleration of joint 1 (forward dynamics)" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s2" derivative="74"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd_m[2])" valueReference="114" description="Derivative of qd_m[2]: the acceleration of joint 2 (forward dynamics)" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s2" derivative="75"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd_m[3])" valueReference="115" description="Derivative of qd_m[3]: the acceleration of joint 3 (forward dynamics)" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s2" derivative="76"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="65" dependencies="65"/>
      <Unknown index="66" dependencies="66"/>
      <Unknown index="67" dependencies="67"/>
      <Unknown index="68" dependencies="68"/>
      <Unknown index="69" dependencies="69"/>
      <Unknown index="70" dependencies="70"/>
      <Unknown index="71" dependencies="71"/>
      <Unknown index="72" dependencies="72"/>
      <Unknown index="73" dependencies="73"/>
      <Unknown index="74" dependencies="74"/>
      <Unknown index="75" dependencies="75"/>
      <Unknown index="76" dependencies="76"/>
      <Unknown index="77" dependencies="65 66 67 68 69 70"/>
      <Unknown index="78" dependencies="65 66 67 68 69 70"/>
      <Unknown index="79" dependencies="50 51 52 53 54 55 59 60 61 62 63 64"/>
      <Unknown index="80" dependencies="50 51 52 53 54 55 59 60 61 62 63 64"/>
      <Unknown index="81" dependencies="50 51 52 53 54 55 59 60 61 62 63 64 65 66 67 68 69 70"/>
      <Unknown index="82" dependencies="50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76"/>
      <Unknown index="83" dependencies="50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76"/>
      <Unknown index="84" dependencies="50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76"/>
      <Unknown index="85" dependencies="59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76"/>
      <Unknown index="86" dependencies="59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76"/>
      <Unknown index="87" dependencies="50 51 52 53 54 55 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76"/>
      <Unknown index="88" dependencies="50 51 52 53 54 55 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76"/>
      <Unknown index="89" dependencies="50 51 52 53 54 55 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76"/>
      <Unknown index="90" dependencies="65 66 67 68 69 70"/>
      <Unknown index="91" dependencies="59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76"/>
      <Unknown index="92" dependencies="59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76"/>
      <Unknown index="93" dependencies="59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76"/>
      <Unknown index="94" dependencies="50 51 52 53 54 55 59 60 61 62 63 64 65 66 67 68 69 70"/>
      <Unknown index="95" dependencies="50 51 52 53 54 55 59 60 61 62 63 64 65 66 67 68 69 70"/>
      <Unknown index="96" dependencies="59 60 61 62 63 64 65 66 67"/>
      <Unknown index="97" dependencies="59 60 61 62 63 64 65 66 67"/>
      <Unknown index="98" dependencies="50 51 52 53 54 55 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76"/>
      <Unknown index="99" dependencies="50 51 52 53 54 55 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76"/>
      <Unknown index="100" dependencies="50 51 52 53 54 55 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76"/>
    </Outputs>
    <Derivatives>
      <Unknown index="105" dependencies="71"/>
      <Unknown index="106" dependencies="72"/>
      <Unknown index="107" dependencies="73"/>
      <Unknown index="108" dependencies="74"/>
      <Unknown index="109" dependencies="75"/>
      <Unknown index="110" dependencies="76"/>
      <Unknown index="111" dependencies="50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76"/>
      <Unknown index="112" dependencies="50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76"/>
      <Unknown index="113" dependencies="50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76"/>
      <Unknown index="114" dependencies="50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76"/>
      <Unknown index="115" dependencies="50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76"/>
      <Unknown index="116" dependencies="50 51 52 53 54 55 56 57 58 59 60 61 62 63 64 65 66 67 68 69 70 71 72 73 74 75 76"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="65"/>
      <Unknown index="66"/>
      <Unknown index="67"/>
      <Unknown index="68" dependencies="40"/>
      <Unknown index="69" dependencies="41"/>
      <Unknown index="70" dependencies="42"/>
      <Unknown index="71" dependencies=""/>
      <Unknown index="72" dependencies=""/>
      <Unknown index="73" dependencies=""/>
      <Unknown index="74" dependencies=""/>
      <Unknown index="75" dependencies=""/>
      <Unknown index="76" dependencies=""/>
      <Unknown index="77"/>
      <Unknown index="78"/>
      <Unknown index="79"/>
      <Unknown index="80"/>
      <Unknown index="81"/>
      <Unknown index="82"/>
      <Unknown index="83"/>
      <Unknown index="84"/>
      <Unknown index="85"/>
      <Unknown index="86"/>
      <Unknown index="87"/>
      <Unknown index="88"/>
      <Unknown index="89"/>
      <Unknown index="90"/>
      <Unknown index="91"/>
      <Unknown index="92"/>
      <Unknown index="93"/>
      <Unknown index="94"/>
      <Unknown index="95"/>
      <Unknown index="96"/>
      <Unknown index="97"/>
      <Unknown index="98"/>
      <Unknown index="99"/>
      <Unknown index="100"/>
      <Unknown index="105" dependencies=""/>
      <Unknown index="106" dependencies=""/>
      <Unknown index="107" dependencies=""/>
      <Unknown index="108" dependencies=""/>
      <Unknown index="109" dependencies=""/>
      <Unknown index="110" dependencies=""/>
      <Unknown index="111"/>
      <Unknown index="112"/>
      <Unknown index="113"/>
      <Unknown index="114"/>
      <Unknown index="115"/>
      <Unknown index="116"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
