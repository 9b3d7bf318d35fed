<?xml version="1.0" encoding="utf-8"?>
<!-- The coupled station example: the controller, the arm (the plant) and a station module
     carrying the arm's mount, run by libcosim's fixed-step master (a Jacobi scheme: every
     simulator steps from t to t + h on the outputs of t). Each input is connected to the
     output of the same name:
       controller tau[i]                      -> plant tau[i]
       plant q_b, q_m, qd_b, qd_m             -> controller (the measured state)
       station mount_x .. mount_omega         -> plant (the springs' far end) and controller
       plant mount_force_x/y, mount_moment_z  -> station (what the base springs put on it)
     The FMUs are the ones `fbrms fmu` writes to out/fmu: the default 3-link arm and the LQR
     law. libcosim ignores FMI enumerations such as the law `controller`: for another law,
     build the FMUs with the law option of `fbrms fmu`. examples/python/station_osp.py runs
     this file and variants of it (another step, another FMU directory, no controller). -->
<OspSystemStructure xmlns="http://opensimulationplatform.com/MSMI/OSPSystemStructure" version="0.1">
    <StartTime>0.0</StartTime>
    <BaseStepSize>0.001</BaseStepSize>
    <Algorithm>fixedStep</Algorithm>
    <Simulators>
        <Simulator name="controller" source="../../out/fmu/FBRMS_Controller.fmu"/>
        <Simulator name="plant" source="../../out/fmu/FBRMS_Plant.fmu"/>
        <Simulator name="station" source="../../out/fmu/FBRMS_Station.fmu"/>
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
            <Variable simulator="station" name="mount_theta"/>
            <Variable simulator="plant" name="mount_theta"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_theta"/>
            <Variable simulator="controller" name="mount_theta"/>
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
            <Variable simulator="station" name="mount_omega"/>
            <Variable simulator="plant" name="mount_omega"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="station" name="mount_omega"/>
            <Variable simulator="controller" name="mount_omega"/>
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
            <Variable simulator="plant" name="mount_moment_z"/>
            <Variable simulator="station" name="mount_moment_z"/>
        </VariableConnection>
    </Connections>
</OspSystemStructure>
