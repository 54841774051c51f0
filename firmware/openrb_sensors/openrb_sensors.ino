// BurrowLab sensor board: OpenRB-150 streaming the head IMU (BNO055) and the middle and tail magnetometers
// (MMC5603, behind a TCA9548A mux) as checksummed lines, while keeping the factory USB <-> DYNAMIXEL bridge.
//
// NOT COMPILED YET: arduino-cli and the OpenRB-150 core could not be installed where this was written (no network
// beyond the package registries). Check the pin and port names below against ROBOTIS' OpenRB-150 board definition
// before flashing.
//
// Line protocol (backend/burrowlab/hardware/sensorlink.py is the host side):
//   board -> host  $HELLO,burrowlab-sensors,1*HH
//                  $S,seq,t_ms,qw,qx,qy,qz,ax,ay,az,gx,gy,gz,hx,hy,hz,cal,m1x,m1y,m1z,m2x,m2y,m2z,status*HH
//                  $PONG,n*HH
//   host -> board  $RATE,n*HH  $START*HH  $STOP*HH  $PING,n*HH
// HH is the XOR of the characters between '$' and '*', in hex. Fields are in uT, m/s^2, rad/s.

#include <Wire.h>
#include <Adafruit_Sensor.h>
#include <Adafruit_BNO055.h>
#include <Adafruit_MMC56x3.h>
#include <Dynamixel2Arduino.h>

#define USB_SERIAL Serial        // the PC: the factory bridge to the servo bus
#define DXL_SERIAL Serial1       // the DYNAMIXEL bus
#define SENSOR_SERIAL Serial2    // the sensor stream, on its own UART (a USB-serial adapter on the host)
const int DXL_DIR_PIN = -1;      // OpenRB-150 switches direction in hardware
const uint32_t DXL_BAUD = 1000000;
const uint32_t SENSOR_BAUD = 115200;

const uint8_t MUX_ADDRESS = 0x70;
const uint8_t MUX_CHANNEL_MIDDLE = 0, MUX_CHANNEL_TAIL = 1, MUX_CHANNEL_IMU = 2;

Adafruit_BNO055 imu(55, 0x28);
Adafruit_MMC5603 middle(1), tail(2);
DYNAMIXEL::SerialPortHandler dxl_port(DXL_SERIAL, DXL_DIR_PIN);

bool streaming = false;
uint32_t period_ms = 20, next_sample_ms = 0, seq = 0;
uint8_t status_bits = 0;  // bit0 IMU missing, bit1 middle missing, bit2 tail missing
char line_in[64];
uint8_t line_length = 0;

void select_mux(uint8_t channel) {
  Wire.beginTransmission(MUX_ADDRESS);
  Wire.write(1 << channel);
  Wire.endTransmission();
}

void send_line(const String& body) {
  uint8_t sum = 0;
  for (unsigned int i = 0; i < body.length(); i++) sum ^= body[i];
  char tail_text[6];
  snprintf(tail_text, sizeof(tail_text), "*%02X\r\n", sum);
  SENSOR_SERIAL.print('$');
  SENSOR_SERIAL.print(body);
  SENSOR_SERIAL.print(tail_text);
}

bool checksum_ok(const char* text) {  // text is "BODY*HH" without the '$'
  const char* star = strchr(text, '*');
  if (star == nullptr) return false;
  uint8_t sum = 0;
  for (const char* p = text; p < star; p++) sum ^= *p;
  return strtol(star + 1, nullptr, 16) == sum;
}

void handle_command(char* text) {
  if (!checksum_ok(text)) return;
  *strchr(text, '*') = '\0';
  if (strncmp(text, "RATE,", 5) == 0) {
    long hz = atol(text + 5);
    if (hz >= 1 && hz <= 200) period_ms = 1000 / hz;
  } else if (strcmp(text, "START") == 0) {
    streaming = true;
    next_sample_ms = millis();
  } else if (strcmp(text, "STOP") == 0) {
    streaming = false;
  } else if (strncmp(text, "PING,", 5) == 0) {
    send_line(String("PONG,") + (text + 5));
  }
}

void read_commands() {
  while (SENSOR_SERIAL.available()) {
    char c = SENSOR_SERIAL.read();
    if (c == '$') {
      line_length = 0;
    } else if (c == '\n' || c == '\r') {
      if (line_length > 0) {
        line_in[line_length] = '\0';
        handle_command(line_in);
        line_length = 0;
      }
    } else if (line_length < sizeof(line_in) - 1) {
      line_in[line_length++] = c;
    }
  }
}

void bridge_servo_bus() {  // the factory bridge: bytes pass through both ways
  while (USB_SERIAL.available()) DXL_SERIAL.write(USB_SERIAL.read());
  while (DXL_SERIAL.available()) USB_SERIAL.write(DXL_SERIAL.read());
}

String f4(float value) { return String(value, 4); }

void send_sample() {
  sensors_event_t event;
  String body = String("S,") + (seq++) + "," + millis();
  select_mux(MUX_CHANNEL_IMU);
  imu::Quaternion q = imu.getQuat();
  imu::Vector<3> accel = imu.getVector(Adafruit_BNO055::VECTOR_ACCELEROMETER);
  imu::Vector<3> gyro = imu.getVector(Adafruit_BNO055::VECTOR_GYROSCOPE);
  imu::Vector<3> mag = imu.getVector(Adafruit_BNO055::VECTOR_MAGNETOMETER);
  uint8_t cal_system, cal_gyro, cal_accel, cal_mag;
  imu.getCalibration(&cal_system, &cal_gyro, &cal_accel, &cal_mag);
  body += "," + f4(q.w()) + "," + f4(q.x()) + "," + f4(q.y()) + "," + f4(q.z());
  body += "," + f4(accel.x()) + "," + f4(accel.y()) + "," + f4(accel.z());
  body += "," + f4(gyro.x() * DEG_TO_RAD) + "," + f4(gyro.y() * DEG_TO_RAD) + "," + f4(gyro.z() * DEG_TO_RAD);
  body += "," + f4(mag.x()) + "," + f4(mag.y()) + "," + f4(mag.z()) + "," + String(cal_system);
  select_mux(MUX_CHANNEL_MIDDLE);
  middle.getEvent(&event);
  body += "," + f4(event.magnetic.x) + "," + f4(event.magnetic.y) + "," + f4(event.magnetic.z);
  select_mux(MUX_CHANNEL_TAIL);
  tail.getEvent(&event);
  body += "," + f4(event.magnetic.x) + "," + f4(event.magnetic.y) + "," + f4(event.magnetic.z);
  body += "," + String(status_bits);
  send_line(body);
}

void setup() {
  USB_SERIAL.begin(DXL_BAUD);
  dxl_port.begin(DXL_BAUD);
  SENSOR_SERIAL.begin(SENSOR_BAUD);
  Wire.begin();
  select_mux(MUX_CHANNEL_IMU);
  if (!imu.begin(OPERATION_MODE_NDOF)) status_bits |= 1;
  select_mux(MUX_CHANNEL_MIDDLE);
  if (!middle.begin(0x30, &Wire)) status_bits |= 2;
  select_mux(MUX_CHANNEL_TAIL);
  if (!tail.begin(0x30, &Wire)) status_bits |= 4;
  send_line("HELLO,burrowlab-sensors,1");
}

void loop() {
  bridge_servo_bus();
  read_commands();
  if (streaming && (int32_t)(millis() - next_sample_ms) >= 0) {
    next_sample_ms += period_ms;
    send_sample();
  }
}
