//! The codec of every Kestrel service: prost's, except that a message that does not parse is
//! INVALID_ARGUMENT (the caller sent it) rather than INTERNAL (tonic-prost's choice, which
//! reads as U0's fault and sends clients to retry).

use std::marker::PhantomData;

use prost::Message;
use tonic::Status;
use tonic::codec::{BufferSettings, Codec, DecodeBuf, Decoder};
use tonic_prost::{ProstCodec, ProstDecoder, ProstEncoder};

/// [`ProstCodec`] with parse errors as INVALID_ARGUMENT; named by `build.rs` for the generated code.
#[derive(Debug, Clone)]
pub(crate) struct KestrelCodec<T, U> {
    _pd: PhantomData<(T, U)>,
}

impl<T, U> Default for KestrelCodec<T, U> {
    fn default() -> Self {
        KestrelCodec { _pd: PhantomData }
    }
}

impl<T, U> Codec for KestrelCodec<T, U>
where
    T: Message + Send + 'static,
    U: Message + Default + Send + 'static,
{
    type Encode = T;
    type Decode = U;
    type Encoder = ProstEncoder<T>;
    type Decoder = KestrelDecoder<U>;

    fn encoder(&mut self) -> Self::Encoder {
        ProstCodec::<T, U>::default().encoder()
    }

    fn decoder(&mut self) -> Self::Decoder {
        KestrelDecoder(ProstCodec::<T, U>::default().decoder())
    }
}

/// prost's decoder, with its errors reclassified.
#[derive(Debug, Clone)]
pub(crate) struct KestrelDecoder<U>(ProstDecoder<U>);

impl<U: Message + Default> Decoder for KestrelDecoder<U> {
    type Item = U;
    type Error = Status;

    fn decode(&mut self, buf: &mut DecodeBuf<'_>) -> Result<Option<U>, Status> {
        self.0.decode(buf).map_err(|e| Status::invalid_argument(format!("the message does not parse: {}", e.message())))
    }

    fn buffer_settings(&self) -> BufferSettings {
        self.0.buffer_settings()
    }
}
