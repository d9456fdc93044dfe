//! The CMSDK APB UART of the MPS2-AN386 (Arm DDI 0479, "APB UART"): a
//! one-byte receive buffer and a one-byte transmit buffer. QEMU connects
//! UART0 to the first `-serial` back end and holds further received bytes
//! back until the buffer is read, so reading it loses nothing there; a real
//! part at speed would want a ring buffer filled by the interrupt. The
//! receive interrupt is enabled only to wake the core from `wfi` (the image
//! keeps it masked and takes no handler).

/// UART0's registers.
pub const UART0: usize = 0x4000_4000;

const DATA: usize = 0x000;
const STATE: usize = 0x004;
const CTRL: usize = 0x008;
const INTSTATUS: usize = 0x00C;
const BAUDDIV: usize = 0x010;

const STATE_TX_FULL: u32 = 1 << 0;
const STATE_RX_FULL: u32 = 1 << 1;
const CTRL_TX_EN: u32 = 1 << 0;
const CTRL_RX_EN: u32 = 1 << 1;
const CTRL_RX_INT_EN: u32 = 1 << 3;
const INT_RX: u32 = 1 << 1;

/// UART0's receive interrupt line on the NVIC (QEMU's mps2 boards: UART n
/// receives on IRQ 2n, transmits on 2n + 1).
pub const UART0_RX_IRQ: u32 = 0;

pub struct Uart {
    base: usize,
}

impl Uart {
    /// Enable the UART at `base` for transmit and receive.
    ///
    /// # Safety
    /// `base` is a CMSDK APB UART that nothing else uses.
    pub unsafe fn new(base: usize) -> Uart {
        let u = Uart { base };
        // the smallest divider the UART accepts (16): the baud rate is the
        // serial back end's, not the divider's, under emulation
        u.write_reg(BAUDDIV, 16);
        u.write_reg(CTRL, CTRL_TX_EN | CTRL_RX_EN | CTRL_RX_INT_EN);
        u
    }

    /// A received byte is waiting.
    pub fn rx_ready(&self) -> bool {
        self.read_reg(STATE) & STATE_RX_FULL != 0
    }

    /// Clear the receive interrupt (a byte that comes later sets it again).
    pub fn clear_rx_interrupt(&mut self) {
        self.write_reg(INTSTATUS, INT_RX);
    }

    fn read_reg(&self, off: usize) -> u32 {
        // SAFETY: a register of the UART that `new` was given.
        unsafe { core::ptr::read_volatile((self.base + off) as *const u32) }
    }

    fn write_reg(&self, off: usize, v: u32) {
        // SAFETY: a register of the UART that `new` was given.
        unsafe { core::ptr::write_volatile((self.base + off) as *mut u32, v) }
    }

    /// The received byte, if one is waiting.
    pub fn read(&mut self) -> Option<u8> {
        if !self.rx_ready() {
            return None;
        }
        Some(self.read_reg(DATA) as u8)
    }

    /// Send `bytes`, waiting for room before each.
    pub fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            while self.read_reg(STATE) & STATE_TX_FULL != 0 {}
            self.write_reg(DATA, u32::from(b));
        }
    }
}
