<?xml version="1.0" encoding="UTF-8"?>
<!-- Every BehaviorTree.CPP 4.10 built-in the studio simulates beyond every_node.xml: scripts, pre/post
     conditions, the async and interruptible nodes, Switch, TryCatch, Loop, the entry-update nodes. -->
<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Parallel name="all" success_count="12" failure_count="6">
      <Sequence name="setup">
        <Script code="n := 0; mode := 'go'"/>
        <SetBlackboard output_key="target" value="dock"/>
        <ScriptCondition code="target == 'dock'"/>
        <UnsetBlackboard key="nothing"/>
        <AsyncSequence name="async"><A/><B _skipIf="n &gt; 5"/></AsyncSequence>
        <AsyncFallback name="afb"><C/><AlwaysSuccess/></AsyncFallback>
      </Sequence>
      <ReactiveSequence name="loop">
        <Repeat num_cycles="2"><D _onSuccess="n += 1"/></Repeat>
        <RetryUntilSuccessful num_attempts="2"><E/></RetryUntilSuccessful>
        <KeepRunningUntilFailure><RunOnce then_skip="false"><F/></RunOnce></KeepRunningUntilFailure>
      </ReactiveSequence>
      <IfThenElse name="ite"><G/><H _while="n &lt; 10"/><AlwaysFailure/></IfThenElse>
      <WhileDoElse name="wde"><I/><J/><K/></WhileDoElse>
      <Switch3 name="sw" variable="{mode}" case_1="stop" case_2="go" case_3="wait">
        <L/><M/><N/><AlwaysFailure/>
      </Switch3>
      <TryCatch name="tc"><O/><P/><AlwaysSuccess/></TryCatch>
      <ParallelAll name="pall" max_failures="2"><Q/><R/></ParallelAll>
      <Precondition if="n &gt;= 0" else="FAILURE"><S _failureIf="n == 99"/></Precondition>
      <LoopInt queue="1;2;3" value="{v}"><T/></LoopInt>
      <Delay delay_msec="200"><U/></Delay>
      <Sleep msec="300"/>
      <SkipUnlessUpdated entry="{target}"><V/></SkipUnlessUpdated>
      <WaitValueUpdate entry="{n}"><W/></WaitValueUpdate>
      <WasEntryUpdated entry="{n}" _post="seen := 1"/>
      <SubTree ID="Sub" goal="{target}" speed="2"/>
    </Parallel>
  </BehaviorTree>
  <BehaviorTree ID="Sub">
    <Sequence><ScriptCondition code="goal == 'dock' &amp;&amp; speed == 2"/><X/></Sequence>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="A"/><Action ID="B"/><Action ID="C"/><Action ID="D"/><Action ID="E"/><Action ID="F"/>
    <Condition ID="G"/><Action ID="H"/><Condition ID="I"/><Action ID="J"/><Action ID="K"/><Action ID="L"/>
    <Action ID="M"/><Action ID="N"/><Action ID="O"/><Action ID="P"/><Action ID="Q"/><Action ID="R"/>
    <Action ID="S"/><Action ID="T"/><Action ID="U"/><Action ID="V"/><Action ID="W"/><Action ID="X"/>
  </TreeNodesModel>
</root>
