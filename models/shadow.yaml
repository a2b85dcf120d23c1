# The Shadow Dexterous Hand (right), set up for power grasps.
# Model: models/shadow/shadow.urdf, converted by models/make_shadow_urdf.py from the MJCF and
# STL meshes of gymnasium-robotics (MIT package; the hand assets' notice,
# models/shadow/LICENSE.md: based on ShadowRobot's sr_description models and on code by
# Vikash Kumar under the Apache License 2.0). Joint names: Shadow's numbering (J1 distal ...
# J4 abduction, LFJ5, THJ1 ... THJ5). Schema: docs/hands.md.
format: drake_grasp.hand/1
name: shadow
urdf: shadow/shadow.urdf
palm:
  body: palm
  frame: palm_H          # on the palm's face, between the middle and ring fingers, mid-height
  approach: [0, 0, 1]    # z_H, out of the palm (x_H toward the thumb, y_H toward the fingers)
fingers:
  ff: [ffknuckle, ffproximal, ffmiddle, ffdistal]
  mf: [mfknuckle, mfproximal, mfmiddle, mfdistal]
  rf: [rfknuckle, rfproximal, rfmiddle, rfdistal]
  lf: [lfmetacarpal, lfknuckle, lfproximal, lfmiddle, lfdistal]
  th: [thbase, thproximal, thhub, thmiddle, thdistal]
preshape:
  # Finger abduction: the four J4 fan out symmetrically about the middle/ring gap, adjacent
  # fingers separating by 2/3 s each; s = 0 is the fingers parallel (they are 2 mm apart
  # there, so adduction, s < 0, is left out).
  - name: spread
    joints: {FFJ4: 1.0, MFJ4: 0.3333333333333333, RFJ4: -0.3333333333333333, LFJ4: -1.0}
    range: [0.0, 0.349]
  # THJ5 turns the thumb about its own axis, which turns the plane it flexes in (THJ2, THJ1).
  # Its upper limit is 1.047; above 0.85 the open thumb's middle link touches the palm's
  # thenar hull (at THJ4 near 0.6), so the search stops there (1.5 mm clearance at 0.85).
  - name: thumb_rotation
    joints: {THJ5: 1.0}
    range: [-1.047, 0.85]
  # THJ4 swings the thumb out of the palm plane, in front of the palm (0 = in the palm plane)
  - name: thumb_abduction
    joints: {THJ4: 1.0}
    range: [0.0, 1.222]
closing:
  # Fingers: J3 (knuckle flexion) and J2 close at the same speed; J1 follows J2 (below).
  # J2 stops at 1.375 so that its follower J1 = 1.1418 * J2 stays inside J1's limit 1.571.
  - {joint: FFJ3, open: 0.0, closed: 1.571}
  - {joint: FFJ2, open: 0.0, closed: 1.375}
  - {joint: MFJ3, open: 0.0, closed: 1.571}
  - {joint: MFJ2, open: 0.0, closed: 1.375}
  - {joint: RFJ3, open: 0.0, closed: 1.571}
  - {joint: RFJ2, open: 0.0, closed: 1.375}
  - {joint: LFJ3, open: 0.0, closed: 1.571}
  - {joint: LFJ2, open: 0.0, closed: 1.375}
  # Thumb: THJ2 and THJ1 flex toward negative angles (THJ1's range is [-1.571, 0]); THJ2 at
  # a third of the speed, so that both reach their closed positions together.
  - {joint: THJ2, open: 0.0, closed: -0.524, speed: 0.3333333333333333}
  - {joint: THJ1, open: 0.0, closed: -1.571}
couplings:
  # The MJCF's tendons T_FFJ1c ... T_LFJ1c hold 0.00705 J1 - 0.00805 J2 = 0 (MJCF names J0,
  # J1): J1 = (0.00805 / 0.00705) J2, the Shadow hand's underactuated distal joint.
  - {joint: FFJ1, follows: FFJ2, ratio: 1.1418439716312057, offset: 0.0}
  - {joint: MFJ1, follows: MFJ2, ratio: 1.1418439716312057, offset: 0.0}
  - {joint: RFJ1, follows: RFJ2, ratio: 1.1418439716312057, offset: 0.0}
  - {joint: LFJ1, follows: LFJ2, ratio: 1.1418439716312057, offset: 0.0}
fixed:
  LFJ5: 0.0   # little-finger metacarpal (palm cupping), held flat
  THJ3: 0.0   # thumb proximal twist (range +-0.209), held straight
self_collision:
  # Link pairs whose convex hulls overlap in the open hand by design, at every preshape: the
  # two links meet at a joint with a massless/meshless or small link between them, so Drake's
  # parent-child filter does not cover them (measured by tests/test_models.py):
  exclude:
    - [palm, ffproximal]          # F3's base sits in the palm's knuckle hollow (ffknuckle between)
    - [palm, mfproximal]          #   13.3 / 12.4 / 13.3 mm deep
    - [palm, rfproximal]
    - [lfmetacarpal, lfproximal]  # same for the little finger (lfknuckle between), 11.2 mm
    - [palm, thproximal]          # the thumb's base in the thenar pad (thbase between), 15.4 mm
    - [thproximal, thmiddle]      # the thumb's middle joint (thhub between), 21.3 mm
