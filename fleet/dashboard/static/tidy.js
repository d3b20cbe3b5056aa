// Tidy tree layout (the seed's "Auto arrange"), the same idea as robot_agent/bt/layout.py.
//
// Every subtree is laid out on its own with its root at x = 0, giving its left and right contour per
// depth. Siblings are then placed left to right, each pushed right just far enough that at every depth
// its left contour clears the right contour of those already placed (plus a gap); the parent sits centred
// over its first and last child. Boxes never overlap and, since subtrees never interleave, links never
// cross. Boxes may have any width. Rows are as tall as their tallest box.

export function tidyLayout(root, size, children, opts = {}) {
  const hgap = opts.hgap ?? 16, vgap = opts.vgap ?? 36, margin = opts.margin ?? 10;
  const rel = new Map();   // node -> x relative to its parent
  const depthOf = new Map();

  function place(node, depth) {
    depthOf.set(node, depth);
    const [w] = size(node);
    const kids = children(node);
    if (!kids.length) return [[-w / 2], [w / 2]];
    const offsets = [];
    const accL = [], accR = [];
    for (const kid of kids) {
      const [left, right] = place(kid, depth + 1);
      let off = 0;
      if (offsets.length) {
        off = -Infinity;
        const common = Math.min(left.length, accR.length);
        for (let d = 0; d < common; d++) off = Math.max(off, accR[d] - left[d] + hgap);
      }
      offsets.push(off);
      for (let d = 0; d < left.length; d++) {
        if (d < accL.length) accR[d] = Math.max(accR[d], right[d] + off);
        else { accL.push(left[d] + off); accR.push(right[d] + off); }
      }
    }
    const mid = (offsets[0] + offsets[offsets.length - 1]) / 2;
    kids.forEach((kid, i) => rel.set(kid, offsets[i] - mid));
    return [[-w / 2, ...accL.map(v => v - mid)], [w / 2, ...accR.map(v => v - mid)]];
  }

  const [left] = place(root, 0);
  const rows = [];
  for (const [node, d] of depthOf) rows[d] = Math.max(rows[d] || 0, size(node)[1]);
  const tops = [margin];
  for (let d = 1; d < rows.length; d++) tops.push(tops[d - 1] + rows[d - 1] + vgap);
  const shift = margin - Math.min(...left);
  const boxes = new Map();
  const stack = [[root, shift]];
  while (stack.length) {
    const [node, x] = stack.pop();
    const [w, h] = size(node);
    const d = depthOf.get(node);
    boxes.set(node, { x, y: tops[d] + (rows[d] - h) / 2, w, h, depth: d });
    for (const kid of children(node)) stack.push([kid, x + rel.get(kid)]);
  }
  return boxes;
}

export function extent(boxes, margin = 10) {
  let w = 0, h = 0;
  for (const b of boxes.values()) { w = Math.max(w, b.x + b.w / 2); h = Math.max(h, b.y + b.h); }
  return [w + margin, h + margin];
}
