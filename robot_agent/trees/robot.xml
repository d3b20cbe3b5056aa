<?xml version="1.0" encoding="UTF-8"?>
<!--
  The robot's behavior tree (seed, section 3.2.1, Figures 20-26).

  The seed ticks every node from the root at each interval (its Algorithms 1 and 2 keep no memory between
  ticks), so every control node here is a Reactive one: Perception, the Keep-alive checks and CanContinue
  run again on every tick, and a RUNNING action lower in the tree is halted when an earlier check now
  decides otherwise. The three CallHelp leaves are twins (_twin): one help call, one status.
-->
<root BTCPP_format="4" main_tree_to_execute="Robot">
  <BehaviorTree ID="Robot">
    <ReactiveSequence name="Root">
      <ReactiveFallback name="Emergency">
        <Perception/>
        <CallHelp _twin="CallHelp"/>
      </ReactiveFallback>
      <ReactiveFallback name="Keep-alive">
        <ReactiveSequence name="Committed">
          <IsCommitted/>
          <ReactiveFallback name="Transfer task">
            <CanContinue/>
            <TransferTask/>
            <CallHelp _twin="CallHelp"/>
          </ReactiveFallback>
        </ReactiveSequence>
        <ReactiveSequence name="Not committed">
          <IsNotCommitted/>
          <ReactiveFallback name="Return and recharge">
            <ReactiveSequence name="Return">
              <CanReturn/>
              <ReturnAndRecharge/>
            </ReactiveSequence>
            <CallHelp _twin="CallHelp"/>
          </ReactiveFallback>
        </ReactiveSequence>
      </ReactiveFallback>
      <ReactiveFallback name="Task selection">
        <ReactiveSequence name="Get a task">
          <IsNotCommitted/>
          <NegotiateTask/>
        </ReactiveSequence>
        <ReactiveSequence name="Execute">
          <ExecuteTask/>
          <NotifyFinish/>
        </ReactiveSequence>
        <CommitmentChanged/>
      </ReactiveFallback>
    </ReactiveSequence>
  </BehaviorTree>
  <TreeNodesModel>
    <!-- Send a help call: robot id, position and, when known, the reason -->
    <Action ID="CallHelp"/>
    <!-- Continue the committed task -->
    <Action ID="ExecuteTask"/>
    <!-- Bid for a task in the stations' auctions (BID from the CID) -->
    <Action ID="NegotiateTask"/>
    <!-- Report the finished task and store its context in the CID -->
    <Action ID="NotifyFinish"/>
    <!-- Read the robot's sensors and state for this tick -->
    <Action ID="Perception"/>
    <!-- Go back to the nearest station and recharge -->
    <Action ID="ReturnAndRecharge"/>
    <!-- Hand the rest of the task to a better-placed robot -->
    <Action ID="TransferTask"/>
    <!-- The CID predicts the robot can finish its task -->
    <Condition ID="CanContinue"/>
    <!-- The CID predicts the robot can reach the nearest station -->
    <Condition ID="CanReturn"/>
    <!-- The robot was committed and transferred its task in this tick -->
    <Condition ID="CommitmentChanged"/>
    <!-- The robot has a task -->
    <Condition ID="IsCommitted"/>
    <!-- The robot has no task -->
    <Condition ID="IsNotCommitted"/>
  </TreeNodesModel>
</root>
