<?xml version="1.0" encoding="utf-8"?>
<!-- The specimen (FdemSpecimen.fmu, the shipped UCS case) in a servo-controlled loading
     frame (ServoFrame.fmu, fmu/servo_frame/servo_frame.py), for libcosim and for the fmpy
     master of analysis/examples/servo_frame_cosim.py, which both read this file.

     Paths are relative to this file: scripts/pack-fmu.sh writes both FMUs into
     target/fmu/ (the fmu-dir option of servo_frame_cosim.py points elsewhere).

     One fixed step for both, 10 us (libcosim's fixedStep algorithm: both FMUs step from
     the same time with the inputs of that time, then the outputs go to the inputs).
     The frame's parameters are its start values (docs/servo-frame.md) but for the mode:
     load control at 50 GPa/s (3e9 N/m per s on the 60 mm width) to 60 % of 200 MPa, then
     platen-displacement control at 0.1 m/s through the peak. The frame's cell pressure
     goes to the specimen's confining_pressure: 0 here (no cell, a uniaxial test);
     set frame.confining_pressure for a confined one (docs/servo-frame.md). -->
<OspSystemStructure xmlns="http://opensimulationplatform.com/MSMI/OSPSystemStructure" version="0.1">
    <StartTime>0.0</StartTime>
    <BaseStepSize>1e-5</BaseStepSize>
    <Algorithm>fixedStep</Algorithm>
    <Simulators>
        <Simulator name="specimen" source="../../../target/fmu/FdemSpecimen.fmu" stepSize="1e-5">
            <InitialValues>
                <InitialValue variable="case"><String value="ucs"/></InitialValue>
                <InitialValue variable="element_size"><Real value="2.5e-3"/></InitialValue>
                <InitialValue variable="threads"><Integer value="1"/></InitialValue>
                <InitialValue variable="platen_friction"><Real value="0.5"/></InitialValue>
            </InitialValues>
        </Simulator>
        <Simulator name="frame" source="../../../target/fmu/ServoFrame.fmu" stepSize="1e-5">
            <InitialValues>
                <InitialValue variable="control_mode"><Integer value="2"/></InitialValue>
                <InitialValue variable="load_rate"><Real value="3e9"/></InitialValue>
                <InitialValue variable="expected_peak_force"><Real value="1.2e7"/></InitialValue>
                <InitialValue variable="switch_fraction"><Real value="0.6"/></InitialValue>
                <InitialValue variable="displacement_rate"><Real value="0.1"/></InitialValue>
                <InitialValue variable="frame_stiffness"><Real value="1.5e11"/></InitialValue>
            </InitialValues>
        </Simulator>
    </Simulators>
    <Connections>
        <VariableConnection>
            <Variable simulator="specimen" name="axial_force"/>
            <Variable simulator="frame" name="axial_force"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="specimen" name="platen_displacement"/>
            <Variable simulator="frame" name="platen_displacement"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="frame" name="platen_velocity"/>
            <Variable simulator="specimen" name="platen_velocity"/>
        </VariableConnection>
        <VariableConnection>
            <Variable simulator="frame" name="confining_pressure"/>
            <Variable simulator="specimen" name="confining_pressure"/>
        </VariableConnection>
    </Connections>
</OspSystemStructure>
