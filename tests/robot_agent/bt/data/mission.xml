<?xml version="1.0" encoding="UTF-8"?>
<!-- A BehaviorTree.CPP v4 file of our own: includes, SubTree remapping (explicit, literal, {=} and
     _autoremap), compact and explicit syntax, the seed's aliases, a twin group and a Flipper. -->
<root BTCPP_format="4" main_tree_to_execute="Mission">
  <include path="lib/moves.xml"/>
  <BehaviorTree ID="Mission">
    <Sequence name="mission">
      <SetGoal output="{target}" value="dock-3"/>
      <SubTree ID="GoTo" name="go to target" goal="{target}" speed="0.8" result="{arrival}"/>
      <SubTree ID="Report" _autoremap="true"/>
      <Selector name="seed names">
        <Invert><Action ID="Check" expect="{arrival}"/></Invert>
        <Success><Check expect="nowhere"/></Success>
      </Selector>
      <Fallback>
        <Flipper/>
        <Log message="flipped" _twin="log"/>
      </Fallback>
      <Log message="flipped" _twin="log"/>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Report">
    <Log message="{arrival}"/>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="SetGoal">
      <output_port name="output" type="std::string"/>
      <input_port name="value" type="std::string"/>
    </Action>
    <Action ID="Log">
      <input_port name="message" type="std::string"/>
    </Action>
    <Action ID="Check">
      <input_port name="expect" type="std::string"/>
    </Action>
  </TreeNodesModel>
</root>
