#![no_main]
// Raw grids: the first 8 bytes choose the layout (dims, type, endian, header bytes), the rest
// is the file.
use libfuzzer_sys::fuzz_target;
use lightprop_scene::{Endian, RawLayout, ScalarType, read_raw_volume};

mod common;

fuzz_target!(|data: &[u8]| {
    if data.len() < 8 {
        return;
    }
    let types = [
        ScalarType::U8,
        ScalarType::I8,
        ScalarType::U16,
        ScalarType::I16,
        ScalarType::U32,
        ScalarType::I32,
        ScalarType::F32,
        ScalarType::F64,
    ];
    let layout = RawLayout {
        dims: glam::UVec3::new(data[0] as u32, data[1] as u32, data[2] as u32),
        scalar: types[data[3] as usize % types.len()],
        endian: if data[4] & 1 == 0 { Endian::Little } else { Endian::Big },
        spacing: glam::Vec3::ONE,
        origin: glam::Vec3::ZERO,
        header_bytes: u16::from_le_bytes([data[5], data[6]]) as u64,
    };
    let path = common::scratch().join("fuzz.raw");
    if std::fs::write(&path, &data[8..]).is_ok() {
        let _ = read_raw_volume(&path, &layout, None);
    }
});
