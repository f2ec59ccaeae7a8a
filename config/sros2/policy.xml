<?xml version="1.0" encoding="UTF-8"?>
<!-- SROS2 access control for the thymio_adapt swarm graph (ROS 2 Jazzy, policy format 0.2.0).

     Who may publish what:
       - robots (hal, engine, social nodes, in /<robot>) publish only in their own namespace and,
         the social node only, on /swarm/genome and /swarm/memome;
       - only the supervisor publishes on /experiment/* (start, stop, roster, rejected);
       - only the arena publishes /arena/tick and /clock.
     Robots thymio_0 .. thymio_5 (the seed's 6) are listed; for more, copy a robot's enclave.
     Generate keys and permissions with:
       ros2 security create_keystore keys
       ros2 security create_permissions keys /thymio_adapt/<enclave> config/sros2/policy.xml
     (see README, "Access control with SROS2"). Not testable with the pip wheels of this project:
     their DDS is built without the security plugins. -->
<policy version="0.2.0">
  <enclaves>
    <enclave path="/thymio_adapt/supervisor">
      <profiles>
        <profile ns="/" node="supervisor">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/experiment/start</topic>
            <topic>/experiment/stop</topic>
            <topic>/experiment/roster</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>/experiment/start</topic>
            <topic>/experiment/stop</topic>
            <topic>/experiment/roster</topic>
            <topic>/experiment/rejected</topic>
            <topic>/experiment/config</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/swarm/genome</topic>
            <topic>/swarm/memome</topic>
            <topic>/thymio_0/fitness</topic>
            <topic>/thymio_0/social/ready</topic>
            <topic>/thymio_1/fitness</topic>
            <topic>/thymio_1/social/ready</topic>
            <topic>/thymio_2/fitness</topic>
            <topic>/thymio_2/social/ready</topic>
            <topic>/thymio_3/fitness</topic>
            <topic>/thymio_3/social/ready</topic>
            <topic>/thymio_4/fitness</topic>
            <topic>/thymio_4/social/ready</topic>
            <topic>/thymio_5/fitness</topic>
            <topic>/thymio_5/social/ready</topic>
          </topics>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/thymio_adapt/arena">
      <profiles>
        <profile ns="/" node="arena">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/experiment/start</topic>
            <topic>/experiment/stop</topic>
            <topic>/experiment/roster</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>/arena/tick</topic>
            <topic>/clock</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/thymio_0/sim/wheels</topic>
            <topic>/thymio_1/sim/wheels</topic>
            <topic>/thymio_2/sim/wheels</topic>
            <topic>/thymio_3/sim/wheels</topic>
            <topic>/thymio_4/sim/wheels</topic>
            <topic>/thymio_5/sim/wheels</topic>
          </topics>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/thymio_adapt/thymio_0">
      <profiles>
        <profile ns="/thymio_0" node="hal">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/experiment/start</topic>
            <topic>/experiment/stop</topic>
            <topic>/experiment/roster</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>proximity/raw</topic>
            <topic>proximity/*</topic>
            <topic>sim/wheels</topic>
            <topic>tf</topic>
            <topic>odom</topic>
            <topic>diagnostics</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>wheel_targets</topic>
            <topic>cmd_vel</topic>
            <topic>/arena/tick</topic>
          </topics>
        </profile>
        <profile ns="/thymio_0" node="engine">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/experiment/start</topic>
            <topic>/experiment/stop</topic>
            <topic>/experiment/roster</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>fitness</topic>
            <topic>wheel_targets</topic>
            <topic>social/outbox/genome</topic>
            <topic>social/outbox/memome</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>proximity/raw</topic>
            <topic>social/inbox/genome</topic>
            <topic>social/inbox/memome</topic>
            <topic>social/rejected</topic>
            <topic>social/progress</topic>
          </topics>
        </profile>
        <profile ns="/thymio_0" node="social">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/experiment/start</topic>
            <topic>/experiment/stop</topic>
            <topic>/experiment/roster</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>/swarm/genome</topic>
            <topic>/swarm/memome</topic>
            <topic>social/inbox/genome</topic>
            <topic>social/inbox/memome</topic>
            <topic>social/rejected</topic>
            <topic>social/progress</topic>
            <topic>social/ready</topic>
            <topic>/diagnostics</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/swarm/genome</topic>
            <topic>/swarm/memome</topic>
            <topic>social/outbox/genome</topic>
            <topic>social/outbox/memome</topic>
          </topics>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/thymio_adapt/thymio_1">
      <profiles>
        <profile ns="/thymio_1" node="hal">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/experiment/start</topic>
            <topic>/experiment/stop</topic>
            <topic>/experiment/roster</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>proximity/raw</topic>
            <topic>proximity/*</topic>
            <topic>sim/wheels</topic>
            <topic>tf</topic>
            <topic>odom</topic>
            <topic>diagnostics</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>wheel_targets</topic>
            <topic>cmd_vel</topic>
            <topic>/arena/tick</topic>
          </topics>
        </profile>
        <profile ns="/thymio_1" node="engine">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/experiment/start</topic>
            <topic>/experiment/stop</topic>
            <topic>/experiment/roster</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>fitness</topic>
            <topic>wheel_targets</topic>
            <topic>social/outbox/genome</topic>
            <topic>social/outbox/memome</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>proximity/raw</topic>
            <topic>social/inbox/genome</topic>
            <topic>social/inbox/memome</topic>
            <topic>social/rejected</topic>
            <topic>social/progress</topic>
          </topics>
        </profile>
        <profile ns="/thymio_1" node="social">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/experiment/start</topic>
            <topic>/experiment/stop</topic>
            <topic>/experiment/roster</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>/swarm/genome</topic>
            <topic>/swarm/memome</topic>
            <topic>social/inbox/genome</topic>
            <topic>social/inbox/memome</topic>
            <topic>social/rejected</topic>
            <topic>social/progress</topic>
            <topic>social/ready</topic>
            <topic>/diagnostics</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/swarm/genome</topic>
            <topic>/swarm/memome</topic>
            <topic>social/outbox/genome</topic>
            <topic>social/outbox/memome</topic>
          </topics>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/thymio_adapt/thymio_2">
      <profiles>
        <profile ns="/thymio_2" node="hal">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/experiment/start</topic>
            <topic>/experiment/stop</topic>
            <topic>/experiment/roster</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>proximity/raw</topic>
            <topic>proximity/*</topic>
            <topic>sim/wheels</topic>
            <topic>tf</topic>
            <topic>odom</topic>
            <topic>diagnostics</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>wheel_targets</topic>
            <topic>cmd_vel</topic>
            <topic>/arena/tick</topic>
          </topics>
        </profile>
        <profile ns="/thymio_2" node="engine">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/experiment/start</topic>
            <topic>/experiment/stop</topic>
            <topic>/experiment/roster</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>fitness</topic>
            <topic>wheel_targets</topic>
            <topic>social/outbox/genome</topic>
            <topic>social/outbox/memome</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>proximity/raw</topic>
            <topic>social/inbox/genome</topic>
            <topic>social/inbox/memome</topic>
            <topic>social/rejected</topic>
            <topic>social/progress</topic>
          </topics>
        </profile>
        <profile ns="/thymio_2" node="social">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/experiment/start</topic>
            <topic>/experiment/stop</topic>
            <topic>/experiment/roster</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>/swarm/genome</topic>
            <topic>/swarm/memome</topic>
            <topic>social/inbox/genome</topic>
            <topic>social/inbox/memome</topic>
            <topic>social/rejected</topic>
            <topic>social/progress</topic>
            <topic>social/ready</topic>
            <topic>/diagnostics</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/swarm/genome</topic>
            <topic>/swarm/memome</topic>
            <topic>social/outbox/genome</topic>
            <topic>social/outbox/memome</topic>
          </topics>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/thymio_adapt/thymio_3">
      <profiles>
        <profile ns="/thymio_3" node="hal">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/experiment/start</topic>
            <topic>/experiment/stop</topic>
            <topic>/experiment/roster</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>proximity/raw</topic>
            <topic>proximity/*</topic>
            <topic>sim/wheels</topic>
            <topic>tf</topic>
            <topic>odom</topic>
            <topic>diagnostics</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>wheel_targets</topic>
            <topic>cmd_vel</topic>
            <topic>/arena/tick</topic>
          </topics>
        </profile>
        <profile ns="/thymio_3" node="engine">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/experiment/start</topic>
            <topic>/experiment/stop</topic>
            <topic>/experiment/roster</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>fitness</topic>
            <topic>wheel_targets</topic>
            <topic>social/outbox/genome</topic>
            <topic>social/outbox/memome</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>proximity/raw</topic>
            <topic>social/inbox/genome</topic>
            <topic>social/inbox/memome</topic>
            <topic>social/rejected</topic>
            <topic>social/progress</topic>
          </topics>
        </profile>
        <profile ns="/thymio_3" node="social">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/experiment/start</topic>
            <topic>/experiment/stop</topic>
            <topic>/experiment/roster</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>/swarm/genome</topic>
            <topic>/swarm/memome</topic>
            <topic>social/inbox/genome</topic>
            <topic>social/inbox/memome</topic>
            <topic>social/rejected</topic>
            <topic>social/progress</topic>
            <topic>social/ready</topic>
            <topic>/diagnostics</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/swarm/genome</topic>
            <topic>/swarm/memome</topic>
            <topic>social/outbox/genome</topic>
            <topic>social/outbox/memome</topic>
          </topics>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/thymio_adapt/thymio_4">
      <profiles>
        <profile ns="/thymio_4" node="hal">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/experiment/start</topic>
            <topic>/experiment/stop</topic>
            <topic>/experiment/roster</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>proximity/raw</topic>
            <topic>proximity/*</topic>
            <topic>sim/wheels</topic>
            <topic>tf</topic>
            <topic>odom</topic>
            <topic>diagnostics</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>wheel_targets</topic>
            <topic>cmd_vel</topic>
            <topic>/arena/tick</topic>
          </topics>
        </profile>
        <profile ns="/thymio_4" node="engine">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/experiment/start</topic>
            <topic>/experiment/stop</topic>
            <topic>/experiment/roster</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>fitness</topic>
            <topic>wheel_targets</topic>
            <topic>social/outbox/genome</topic>
            <topic>social/outbox/memome</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>proximity/raw</topic>
            <topic>social/inbox/genome</topic>
            <topic>social/inbox/memome</topic>
            <topic>social/rejected</topic>
            <topic>social/progress</topic>
          </topics>
        </profile>
        <profile ns="/thymio_4" node="social">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/experiment/start</topic>
            <topic>/experiment/stop</topic>
            <topic>/experiment/roster</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>/swarm/genome</topic>
            <topic>/swarm/memome</topic>
            <topic>social/inbox/genome</topic>
            <topic>social/inbox/memome</topic>
            <topic>social/rejected</topic>
            <topic>social/progress</topic>
            <topic>social/ready</topic>
            <topic>/diagnostics</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/swarm/genome</topic>
            <topic>/swarm/memome</topic>
            <topic>social/outbox/genome</topic>
            <topic>social/outbox/memome</topic>
          </topics>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/thymio_adapt/thymio_5">
      <profiles>
        <profile ns="/thymio_5" node="hal">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/experiment/start</topic>
            <topic>/experiment/stop</topic>
            <topic>/experiment/roster</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>proximity/raw</topic>
            <topic>proximity/*</topic>
            <topic>sim/wheels</topic>
            <topic>tf</topic>
            <topic>odom</topic>
            <topic>diagnostics</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>wheel_targets</topic>
            <topic>cmd_vel</topic>
            <topic>/arena/tick</topic>
          </topics>
        </profile>
        <profile ns="/thymio_5" node="engine">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/experiment/start</topic>
            <topic>/experiment/stop</topic>
            <topic>/experiment/roster</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>fitness</topic>
            <topic>wheel_targets</topic>
            <topic>social/outbox/genome</topic>
            <topic>social/outbox/memome</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>proximity/raw</topic>
            <topic>social/inbox/genome</topic>
            <topic>social/inbox/memome</topic>
            <topic>social/rejected</topic>
            <topic>social/progress</topic>
          </topics>
        </profile>
        <profile ns="/thymio_5" node="social">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/experiment/start</topic>
            <topic>/experiment/stop</topic>
            <topic>/experiment/roster</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>/swarm/genome</topic>
            <topic>/swarm/memome</topic>
            <topic>social/inbox/genome</topic>
            <topic>social/inbox/memome</topic>
            <topic>social/rejected</topic>
            <topic>social/progress</topic>
            <topic>social/ready</topic>
            <topic>/diagnostics</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/swarm/genome</topic>
            <topic>/swarm/memome</topic>
            <topic>social/outbox/genome</topic>
            <topic>social/outbox/memome</topic>
          </topics>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>
