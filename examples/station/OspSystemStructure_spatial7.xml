<?xml version="1.0" encoding="utf-8"?>
<!-- The coupled station example in 3-D: the controller, the 7-joint spatial arm (the plant)
     and the 6-DoF station module carrying the arm's mount, run by libcosim's fixed-step
     master (Jacobi). Each input is connected to the output of the same name:
       controller tau[1..7]                         -> plant tau[i]
       plant q_b[1..6], q_m[1..7], qd_b, qd_m       -> controller (the measured state)
       station mount_x .. mount_rz, mount_vx .. wz  -> plant (the springs' far end) and controller
       plant mount_force_x/y/z, mount_moment_x/y/z  -> station (the wrench the base springs put on it)
     The FMUs are the ones `fbrms fmu` writes to out/fmu-spatial7 for the spatial7 scenario
     (the LQR law; for another, build them with the law option of `fbrms fmu`).
     examples/python/station_osp.py runs this file (its spatial7 scenario option). -->
<OspSystemStructure xmlns="http://opensimulationplatform.com/MSMI/OSPSystemStructure" version="0.1">
    <StartTime>0.0</StartTime>
    <BaseStepSize>0.001</BaseStepSize>
    <Algorithm>fixedStep</Algorithm>
    <Simulators>
        <Simulator name="controller" source="../../out/fmu-spatial7/FBRMS_Controller.fmu"/>
        <Simulator name="plant" source="../../out/fmu-spatial7/FBRMS_Plant.fmu"/>
        <Simulator name="station" source="../../out/fmu-spatial7/FBRMS_Station.fmu"/>
    </Simulators>
    <Connections>
        <VariableConnection>
            <Variable simulator="controller" name="tau[1]"/>
            <Variable simulator="plant" name="tau[1]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="controller" name="tau[2]"/>
            <Variable simulator="plant" name="tau[2]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="controller" name="tau[3]"/>
            <Variable simulator="plant" name="tau[3]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="controller" name="tau[4]"/>
            <Variable simulator="plant" name="tau[4]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="controller" name="tau[5]"/>
            <Variable simulator="plant" name="tau[5]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="controller" name="tau[6]"/>
            <Variable simulator="plant" name="tau[6]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="controller" name="tau[7]"/>
            <Variable simulator="plant" name="tau[7]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="q_b[1]"/>
            <Variable simulator="controller" name="q_b[1]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="q_b[2]"/>
            <Variable simulator="controller" name="q_b[2]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="q_b[3]"/>
            <Variable simulator="controller" name="q_b[3]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="q_b[4]"/>
            <Variable simulator="controller" name="q_b[4]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="q_b[5]"/>
            <Variable simulator="controller" name="q_b[5]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="q_b[6]"/>
            <Variable simulator="controller" name="q_b[6]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="q_m[1]"/>
            <Variable simulator="controller" name="q_m[1]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="q_m[2]"/>
            <Variable simulator="controller" name="q_m[2]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="q_m[3]"/>
            <Variable simulator="controller" name="q_m[3]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="q_m[4]"/>
            <Variable simulator="controller" name="q_m[4]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="q_m[5]"/>
            <Variable simulator="controller" name="q_m[5]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="q_m[6]"/>
            <Variable simulator="controller" name="q_m[6]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="q_m[7]"/>
            <Variable simulator="controller" name="q_m[7]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="qd_b[1]"/>
            <Variable simulator="controller" name="qd_b[1]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="qd_b[2]"/>
            <Variable simulator="controller" name="qd_b[2]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="qd_b[3]"/>
            <Variable simulator="controller" name="qd_b[3]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="qd_b[4]"/>
            <Variable simulator="controller" name="qd_b[4]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="qd_b[5]"/>
            <Variable simulator="controller" name="qd_b[5]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="qd_b[6]"/>
            <Variable simulator="controller" name="qd_b[6]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="qd_m[1]"/>
            <Variable simulator="controller" name="qd_m[1]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="qd_m[2]"/>
            <Variable simulator="controller" name="qd_m[2]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="qd_m[3]"/>
            <Variable simulator="controller" name="qd_m[3]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="qd_m[4]"/>
            <Variable simulator="controller" name="qd_m[4]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="qd_m[5]"/>
            <Variable simulator="controller" name="qd_m[5]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="qd_m[6]"/>
            <Variable simulator="controller" name="qd_m[6]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="qd_m[7]"/>
            <Variable simulator="controller" name="qd_m[7]"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_x"/>
            <Variable simulator="plant" name="mount_x"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_x"/>
            <Variable simulator="controller" name="mount_x"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_y"/>
            <Variable simulator="plant" name="mount_y"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_y"/>
            <Variable simulator="controller" name="mount_y"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_z"/>
            <Variable simulator="plant" name="mount_z"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_z"/>
            <Variable simulator="controller" name="mount_z"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_rx"/>
            <Variable simulator="plant" name="mount_rx"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_rx"/>
            <Variable simulator="controller" name="mount_rx"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_ry"/>
            <Variable simulator="plant" name="mount_ry"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_ry"/>
            <Variable simulator="controller" name="mount_ry"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_rz"/>
            <Variable simulator="plant" name="mount_rz"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_rz"/>
            <Variable simulator="controller" name="mount_rz"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_vx"/>
            <Variable simulator="plant" name="mount_vx"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_vx"/>
            <Variable simulator="controller" name="mount_vx"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_vy"/>
            <Variable simulator="plant" name="mount_vy"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_vy"/>
            <Variable simulator="controller" name="mount_vy"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_vz"/>
            <Variable simulator="plant" name="mount_vz"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_vz"/>
            <Variable simulator="controller" name="mount_vz"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_wx"/>
            <Variable simulator="plant" name="mount_wx"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_wx"/>
            <Variable simulator="controller" name="mount_wx"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_wy"/>
            <Variable simulator="plant" name="mount_wy"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_wy"/>
            <Variable simulator="controller" name="mount_wy"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_wz"/>
            <Variable simulator="plant" name="mount_wz"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_wz"/>
            <Variable simulator="controller" name="mount_wz"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="mount_force_x"/>
            <Variable simulator="station" name="mount_force_x"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="mount_force_y"/>
            <Variable simulator="station" name="mount_force_y"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="mount_force_z"/>
            <Variable simulator="station" name="mount_force_z"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="mount_moment_x"/>
            <Variable simulator="station" name="mount_moment_x"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="mount_moment_y"/>
            <Variable simulator="station" name="mount_moment_y"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="plant" name="mount_moment_z"/>
            <Variable simulator="station" name="mount_moment_z"/>
        </VariableConnection>
    </Connections>
</OspSystemStructure>
