//! What the teacher can demonstrate: the scripted actions and their variants.

/// The scripted actions (paper Fig. 3a pushes, §IV-B lifts).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
pub enum ActionKind {
    /// Push the box away from the body (right hand).
    PushForward,
    /// Push the box to the teacher's left (right hand on its right face).
    PushLeft,
    /// Push the box to the teacher's right (left hand on its left face).
    PushRight,
    /// Pinch the box with the right hand and lift it to chest height.
    LiftOneHand,
    /// Squeeze the box between both hands and lift it to chest height.
    LiftTwoHands,
}

impl ActionKind {
    /// All actions.
    pub const ALL: [ActionKind; 5] = [
        ActionKind::PushForward,
        ActionKind::PushLeft,
        ActionKind::PushRight,
        ActionKind::LiftOneHand,
        ActionKind::LiftTwoHands,
    ];

    /// Number of hands the action uses.
    #[must_use]
    pub fn hands(self) -> u8 {
        match self {
            ActionKind::LiftTwoHands => 2,
            _ => 1,
        }
    }

    /// A snake_case label.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            ActionKind::PushForward => "push_forward",
            ActionKind::PushLeft => "push_left",
            ActionKind::PushRight => "push_right",
            ActionKind::LiftOneHand => "lift_one_hand",
            ActionKind::LiftTwoHands => "lift_two_hands",
        }
    }
}

/// Number of small variants of each action (0, 1, 2).
pub const VARIANTS: u8 = 3;

/// A scripted action and its variant: 0 = the plain action; 1 = farther (longer push,
/// higher lift); 2 = a different path (push with the hand higher; lift then draw the box
/// towards the chest (two hands) or carry it to the right (one hand)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct Action {
    /// What is done.
    pub kind: ActionKind,
    /// Which small variant, `0..VARIANTS`.
    pub variant: u8,
}

impl Action {
    /// Variant 0 of `kind`.
    #[must_use]
    pub fn plain(kind: ActionKind) -> Self {
        Action { kind, variant: 0 }
    }
}
