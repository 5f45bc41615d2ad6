# Exercises the build.rs parser (generated into a #[cfg(test)] module only).
int8 NEG=-128
uint64 BIG=18446744073709551615
float64 HALF=0.5
float32 TEN=1e1
bool YES=True
string GREETING="hi # not a comment"
string BARE=plain text   # a comment
bool b
byte by
char ch
int8 i8v
uint8 u8v
int16 i16v
uint16 u16v
int32 i32v
uint32 u32v
int64 i64v
uint64 u64v
float32 f32v
float64 f64v
string s
string<=5 bounded_s
int32[4] fixed
float64[] unbounded
uint8[<=3] bounded
string[2] strings
Inner inner             # same-package nested
parser_test/Inner[] inners
parser_test/msg/Inner[2] inner_pair
int32 type              # a Rust keyword
int32 with_default -5
float64[3] vec_default [1.0, -2.0, 3.5]
string str_default "a#b"
bool flag_default true
Empty empty
