//! The byte image of a message, written and read without `unsafe`.
//!
//! Every payload is `#[repr(C)]` and built only from `u8`/`u16`/`u32`/`u64`/`i64`/`f64`,
//! fixed arrays of those and nested payload structs, laid out so that the compiler inserts
//! **no padding** (checked at compile time by [`wire_struct!`]). Writing the fields one by one
//! in declaration order, little-endian, therefore yields exactly the bytes the struct occupies
//! in shared memory on a little-endian machine — which is what the raw MCAP channels carry and
//! what a bridge in another language writes.

/// Where a field sits in a payload: one row of the tables in `MESSAGES.md`.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct FieldLayout {
    /// Field name, as in the Rust struct.
    pub name: &'static str,
    /// Byte offset from the start of the payload.
    pub offset: usize,
    /// Size in bytes.
    pub size: usize,
    /// Element type (`f64`, `[f64; 9]`, `ObjectPose`, …).
    pub ty: String,
}

/// A plain-old-data value with a fixed little-endian byte image.
///
/// Implemented for the primitive types the messages use, for fixed arrays of them and, through
/// the crate-private `wire_struct!` macro, for every payload struct.
pub trait Wire: Copy + Sized {
    /// The all-zero value.
    const ZERO: Self;
    /// Size of the byte image (equals `size_of::<Self>()`: there is no padding).
    const SIZE: usize;
    /// Appends the byte image to `out`.
    fn encode_into(&self, out: &mut Vec<u8>);
    /// Reads one value from the front of `input`, advancing it; `None` if `input` is too short.
    fn decode_from(input: &mut &[u8]) -> Option<Self>;
    /// Human-readable type, as used in layout tables.
    fn type_desc() -> String;

    /// The byte image as a new vector.
    fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(Self::SIZE);
        self.encode_into(&mut out);
        out
    }

    /// Decodes a value from exactly [`Self::SIZE`] bytes; `None` for any other length.
    fn from_bytes(bytes: &[u8]) -> Option<Self> {
        if bytes.len() != Self::SIZE {
            return None;
        }
        let mut input = bytes;
        Self::decode_from(&mut input)
    }
}

macro_rules! wire_primitive {
    ($($t:ty),*) => {$(
        impl Wire for $t {
            const ZERO: Self = 0 as $t;
            const SIZE: usize = core::mem::size_of::<$t>();
            fn encode_into(&self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
            fn decode_from(input: &mut &[u8]) -> Option<Self> {
                let (head, rest) = input.split_first_chunk::<{ core::mem::size_of::<$t>() }>()?;
                *input = rest;
                Some(<$t>::from_le_bytes(*head))
            }
            fn type_desc() -> String {
                stringify!($t).to_string()
            }
        }
    )*};
}

wire_primitive!(u8, u16, u32, u64, i32, i64, f64);

impl<T: Wire, const N: usize> Wire for [T; N] {
    const ZERO: Self = [T::ZERO; N];
    const SIZE: usize = T::SIZE * N;
    fn encode_into(&self, out: &mut Vec<u8>) {
        for item in self {
            item.encode_into(out);
        }
    }
    fn decode_from(input: &mut &[u8]) -> Option<Self> {
        if input.len() < Self::SIZE {
            return None;
        }
        let mut out = [T::ZERO; N];
        for item in &mut out {
            *item = T::decode_from(input)?;
        }
        Some(out)
    }
    fn type_desc() -> String {
        format!("[{}; {N}]", T::type_desc())
    }
}

/// Declares a `#[repr(C)]`, `ZeroCopySend` payload struct with a stable cross-language type
/// name, its [`Wire`] image and its layout table, and asserts at compile time that it has no
/// padding (the sum of the field sizes equals the struct size).
macro_rules! wire_struct {
    (
        $(#[$meta:meta])*
        type_name = $type_name:literal;
        pub struct $name:ident {
            $( $(#[$fmeta:meta])* pub $field:ident : $fty:ty ),* $(,)?
        }
    ) => {
        $(#[$meta])*
        #[repr(C)]
        #[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
        #[type_name($type_name)]
        pub struct $name {
            $( $(#[$fmeta])* pub $field: $fty ),*
        }

        const _: () = assert!(
            0 $(+ core::mem::size_of::<$fty>())* == core::mem::size_of::<$name>(),
            concat!(stringify!($name), " would contain padding bytes"),
        );

        impl $crate::wire::Wire for $name {
            const ZERO: Self = Self { $( $field: <$fty as $crate::wire::Wire>::ZERO ),* };
            const SIZE: usize = core::mem::size_of::<$name>();
            fn encode_into(&self, out: &mut Vec<u8>) {
                $( $crate::wire::Wire::encode_into(&self.$field, out); )*
            }
            fn decode_from(input: &mut &[u8]) -> Option<Self> {
                Some(Self { $( $field: <$fty as $crate::wire::Wire>::decode_from(input)? ),* })
            }
            fn type_desc() -> String {
                stringify!($name).to_string()
            }
        }

        impl Default for $name {
            fn default() -> Self {
                <Self as $crate::wire::Wire>::ZERO
            }
        }

        impl $name {
            /// The cross-language type name iceoryx2 matches when a service is opened, and
            /// the MCAP schema name of the raw channel.
            pub const TYPE_NAME: &'static str = $type_name;

            /// Offset, size and type of every field, in declaration order.
            pub fn layout() -> Vec<$crate::wire::FieldLayout> {
                vec![$(
                    $crate::wire::FieldLayout {
                        name: stringify!($field),
                        offset: core::mem::offset_of!($name, $field),
                        size: core::mem::size_of::<$fty>(),
                        ty: <$fty as $crate::wire::Wire>::type_desc(),
                    }
                ),*]
            }
        }
    };
}

pub(crate) use wire_struct;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primitive_images_are_little_endian() {
        assert_eq!(0x0102_0304_u32.to_bytes(), vec![4, 3, 2, 1]);
        assert_eq!(1.0_f64.to_bytes(), 1.0_f64.to_le_bytes().to_vec());
        assert_eq!(u32::from_bytes(&[4, 3, 2, 1]), Some(0x0102_0304));
    }

    #[test]
    fn short_input_is_rejected_not_padded() {
        assert_eq!(u64::from_bytes(&[1, 2, 3]), None);
        assert_eq!(<[f64; 3]>::from_bytes(&[0; 23]), None);
        assert_eq!(<[f64; 3]>::from_bytes(&[0; 25]), None);
    }

    #[test]
    fn nan_payloads_survive_bit_for_bit() {
        let weird = f64::from_bits(0x7ff8_dead_beef_0001);
        let back = f64::from_bytes(&weird.to_bytes()).map(f64::to_bits);
        assert_eq!(back, Some(weird.to_bits()));
    }
}
