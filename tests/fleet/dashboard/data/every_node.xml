<?xml version="1.0" encoding="UTF-8"?>
<!-- Every node the studio simulates, for comparing its JavaScript ticks with btfleet's runtime. -->
<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <ReactiveSequence name="top">
      <Parallel name="both" success_count="2" failure_count="1">
        <Sequence name="seq"><A/><B/></Sequence>
        <Fallback name="fb"><C/><D/></Fallback>
      </Parallel>
      <SequenceWithMemory name="mem"><E/><F/><G/></SequenceWithMemory>
      <ReactiveFallback name="rfb">
        <Inverter><H/></Inverter>
        <Repeat num_cycles="3"><I/></Repeat>
        <RetryUntilSuccessful num_attempts="2"><J/></RetryUntilSuccessful>
      </ReactiveFallback>
      <Timeout msec="250"><K/></Timeout>
      <ForceSuccess><AlwaysFailure/></ForceSuccess>
      <Fallback name="ff"><ForceFailure><Flipper/></ForceFailure><AlwaysSuccess/></Fallback>
      <SubTree ID="Leaves"/>
    </ReactiveSequence>
  </BehaviorTree>
  <BehaviorTree ID="Leaves">
    <Fallback>
      <L _twin="l"/>
      <Sequence><M/><L _twin="l"/></Sequence>
    </Fallback>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="A"/><Action ID="B"/><Condition ID="C"/><Action ID="D"/><Action ID="E"/><Action ID="F"/>
    <Action ID="G"/><Condition ID="H"/><Action ID="I"/><Action ID="J"/><Action ID="K"/><Action ID="L"/>
    <Action ID="M"/>
  </TreeNodesModel>
</root>
