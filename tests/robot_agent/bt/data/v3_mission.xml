<?xml version="1.0"?>
<!-- A BehaviorTree.CPP version 3 file (as Groot 1 writes them): SequenceStar, a version 3 SubTree whose
     ports are blackboard keys without braces, a SubTreePlus with __autoremap. -->
<root BTCPP_format="3" main_tree_to_execute="Mission">
  <BehaviorTree ID="Mission">
    <SequenceStar name="Steps">
      <SetBlackboard output_key="target" value="dock"/>
      <SubTree ID="GoTo" goal="target"/>
      <SubTreePlus ID="Report" __autoremap="true"/>
      <RetryUntilSuccesful num_attempts="2">
        <AlwaysSuccess/>
      </RetryUntilSuccesful>
    </SequenceStar>
  </BehaviorTree>
  <BehaviorTree ID="GoTo">
    <ScriptCondition code="goal == 'dock'"/>
  </BehaviorTree>
  <BehaviorTree ID="Report">
    <Script code="reported := target"/>
  </BehaviorTree>
</root>
