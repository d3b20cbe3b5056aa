<?xml version="1.0" encoding="UTF-8"?>
<root BTCPP_format="4">
  <BehaviorTree ID="GoTo">
    <ReactiveSequence>
      <Action ID="Move" goal="{goal}" speed="{speed}" arrived="{=}"/>
      <Store from="{arrived}" to="{result}"/>
    </ReactiveSequence>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="Move">
      <input_port name="goal" type="std::string"/>
      <input_port name="speed" type="double" default="1.0"/>
      <output_port name="arrived" type="std::string" default="{=}"/>
    </Action>
    <Action ID="Store">
      <input_port name="from" type="std::string"/>
      <output_port name="to" type="std::string"/>
    </Action>
    <SubTree ID="GoTo">
      <input_port name="goal"/>
      <input_port name="speed" default="1.0"/>
      <output_port name="result" default="{result}"/>
    </SubTree>
  </TreeNodesModel>
</root>
